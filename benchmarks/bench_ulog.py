"""Benchmark: reading a ~100 MB PX4 ULog and aligning its standard channels vs plain pyulog.

The shared logs (``../shared/data/px4``, 0.9 and 1.6 MB) are far below the 100 MB
the issue names, so the benchmark first writes a temporary large log: the shared
log's header and definitions, its data section, then its data messages ('D')
repeated with every time stamp shifted by the log's duration per copy, until the
file reaches ``--mb`` megabytes (:func:`large_ulog`; deleted afterwards). Side by
side on that file, in one run:

* ``pyulog``: ``pyulog.ULog(path)`` (parse only, every topic);
* ``read + align``: :func:`aerosid.read` (the standard-channel topics parsed at
  once, the others on first access) and :func:`aerosid.preprocess.align` of every
  standard channel;
* ``all + align``: the same with every topic parsed up front
  (``aerosid.read(path, topics="all")``).

Run: ``.venv/bin/python benchmarks/bench_ulog.py [--mb 100] [--repeat 1] [LOG.ulg]``.
"""

from __future__ import annotations

import argparse
import struct
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
LOG = ROOT.parent / "shared" / "data" / "px4" / "pyulog_sample_px4_events_sitl_v1.15.ulg"
_HEADER = 16


def _messages(raw: bytes):
    """(offset, size, type) of every message after the file header."""
    pos, out = _HEADER, []
    while pos + 3 <= len(raw):
        size, kind = struct.unpack_from("<HB", raw, pos)
        if pos + 3 + size > len(raw):
            break
        out.append((pos, size, kind))
        pos += 3 + size
    return out


def large_ulog(source: Path, target_mb: float, path: Path) -> float:
    """Write ``path``: ``source`` with its data messages repeated to ``target_mb`` MB.

    Each copy shifts the time stamp (the first field, uint64 µs) of every data
    message by the log's span, so every topic stays monotonic. Returns the size [MB].
    """
    raw = source.read_bytes()
    data = [(o, s) for o, s, k in _messages(raw) if k == ord("D") and s >= 10]
    block = b"".join(raw[o:o + 3 + s] for o, s in data)
    # offsets of the time stamps inside ``block``: 3-byte header + uint16 msg_id
    starts = np.cumsum([0] + [3 + s for _, s in data[:-1]]) + 5
    stamps = np.array([struct.unpack_from("<Q", raw, o + 5)[0] for o, _ in data], np.uint64)
    span = int(stamps.max() - stamps.min()) + 1000
    idx = starts[:, None] + np.arange(8)
    base = np.frombuffer(block, np.uint8)
    copies = max(0, int(np.ceil((target_mb * 1e6 - len(raw)) / len(block))))
    with path.open("wb") as f:
        f.write(raw)
        for k in range(1, copies + 1):
            out = base.copy()
            out[idx] = (stamps + np.uint64(k * span)).view(np.uint8).reshape(-1, 8)
            f.write(out.tobytes())
    return path.stat().st_size / 1e6


def best_of(fn, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("log", nargs="?", type=Path, default=LOG)
    parser.add_argument("--mb", type=float, default=100.0)
    parser.add_argument("--repeat", type=int, default=1)
    args = parser.parse_args()
    if not args.log.exists():
        raise SystemExit(f"{args.log} is absent (../shared/data/px4)")
    from pyulog import ULog

    import aerosid
    from aerosid.preprocess.align import align

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "large.ulg"
        mb = large_ulog(args.log, args.mb, path)
        n = align(aerosid.read(path)).n_samples
        t_py = best_of(lambda: ULog(str(path)), args.repeat)
        t_rd = best_of(lambda: align(aerosid.read(path)), args.repeat)
        t_all = best_of(lambda: align(aerosid.read(path, topics="all")), args.repeat)
    print(f"{args.log.name} repeated to {mb:.1f} MB ({n} aligned samples), best of "
          f"{args.repeat}:")
    print(f"  pyulog parse (all topics)        {t_py:7.2f} s")
    print(f"  aerosid read + align             {t_rd:7.2f} s   ratio {t_rd / t_py:5.2f}")
    print(f"  aerosid read all topics + align  {t_all:7.2f} s   ratio {t_all / t_py:5.2f}")


if __name__ == "__main__":
    main()
