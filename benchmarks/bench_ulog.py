"""Benchmark: reading a PX4 ULog and aligning its standard channels vs plain pyulog parsing.

Side by side in one run, on the shared logs (``../shared/data/px4``):

* ``pyulog``: ``pyulog.ULog(path)`` (parse only);
* ``aerosid read``: :func:`aerosid.read` (pyulog parse + FlightLog of topics);
* ``read + align``: plus :func:`aerosid.preprocess.align` of every standard channel;
* ``std + align``: the same reading only the standard-channel topics
  (``aerosid.read(path, topics="standard")``, pyulog's message filter).

The shared logs are 0.9 and 1.6 MB, far below the 100 MB the issue names; the
script prints throughput (MB/s) and the time scaled linearly to 100 MB. Run:
``.venv/bin/python benchmarks/bench_ulog.py [--repeat N] [LOG.ulg ...]``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LOGS = sorted((ROOT.parent / "shared" / "data" / "px4").glob("*.ulg"))


def best_of(fn, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("logs", nargs="*", type=Path, default=LOGS)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    from pyulog import ULog

    import aerosid
    from aerosid.preprocess.align import align

    if not args.logs:
        raise SystemExit("no ULog files given and ../shared/data/px4 is absent")
    print(f"{'log':40s} {'MB':>5s} {'pyulog s':>9s} {'read s':>7s} {'read+align s':>12s} "
          f"{'std+align s':>11s} {'ratio':>6s} {'100 MB s':>9s} {'std 100 MB s':>12s}")
    for path in args.logs:
        mb = path.stat().st_size / 1e6
        t_py = best_of(lambda p=path: ULog(str(p)), args.repeat)
        t_rd = best_of(lambda p=path: aerosid.read(p), args.repeat)
        t_al = best_of(lambda p=path: align(aerosid.read(p)), args.repeat)
        t_st = best_of(lambda p=path: align(aerosid.read(p, topics="standard")), args.repeat)
        print(f"{path.name:40s} {mb:5.2f} {t_py:9.4f} {t_rd:7.4f} {t_al:12.4f} {t_st:11.4f} "
              f"{t_al / t_py:6.2f} {100 * t_al / mb:9.2f} {100 * t_st / mb:12.2f}")
    print("ratio = (read + align) / pyulog; '100 MB s' scales each time linearly with size")


if __name__ == "__main__":
    main()
