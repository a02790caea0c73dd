"""Run a peer toolbox (SIDPAC, FVSysID) under GNU Octave, side by side with aerosid.

The benchmarks write a small Octave driver of their own to a temporary folder, put the peer's
folder (named by an environment variable) on Octave's path and run ``octave-cli`` once. The
driver reports with lines ``AEROSID_PEER <key> <values...>`` on standard output; the peer's
own printing is discarded. Octave runs single-threaded (``OMP_NUM_THREADS=1``,
``OPENBLAS_NUM_THREADS=1``), as the peers' recorded times in ../shared/data/README.md were.
"""

from __future__ import annotations

import os
import resource
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

MARK = "AEROSID_PEER"


@dataclass(frozen=True)
class PeerRun:
    """What the Octave driver reported.

    Attributes
    ----------
    values : dict
        ``key -> list of floats`` from the driver's ``AEROSID_PEER`` lines.
    process_cpu_s : float
        CPU seconds of the whole ``octave-cli`` process (start-up and data loading included).
    octave : str
        Octave version string.
    """

    values: dict[str, list[float]]
    process_cpu_s: float
    octave: str


def run_octave(env_var: str, files: dict[str, str], main: str,
               env: dict[str, str] | None = None, timeout_s: float = 900.0
               ) -> tuple[PeerRun | None, str]:
    """Run ``main`` (one of ``files``) under ``octave-cli`` with the peer folder on the path.

    Parameters
    ----------
    env_var : str
        Environment variable naming the peer's folder (``AEROSID_SIDPAC``, ``AEROSID_FVSYSID``).
    files : dict
        ``file name -> Octave source`` written to a temporary working folder.
    main : str
        The driver to run (a key of ``files``).
    env : dict, optional
        Extra environment variables for the driver (e.g. the data file's path).
    timeout_s : float
        Wall-clock limit [s].

    Returns
    -------
    (PeerRun or None, str)
        The run, or None with the reason why the peer was not measured.
    """
    folder = os.environ.get(env_var, "")
    if not folder:
        return None, f"{env_var} is not set"
    if not Path(folder).is_dir():
        return None, f"{env_var}={folder} is not a folder"
    exe = shutil.which("octave-cli")
    if exe is None:
        return None, "octave-cli is not on PATH"
    run_env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1",
                   AEROSID_PEER_DIR=str(Path(folder).resolve()), **(env or {}))
    with tempfile.TemporaryDirectory(prefix="aerosid-peer-") as tmp:
        for name, text in files.items():
            Path(tmp, name).write_text(text)
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        try:
            proc = subprocess.run([exe, "--no-gui", "--quiet", "--norc", main], cwd=tmp,
                                  env=run_env, capture_output=True, text=True,
                                  timeout=timeout_s, check=False)
        except subprocess.TimeoutExpired:
            return None, f"octave-cli ran past {timeout_s:.0f} s"
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    values: dict[str, list[float]] = {}
    octave = ""
    for line in proc.stdout.splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[0] == MARK:
            if parts[1] == "octave":
                octave = " ".join(parts[2:])
            else:
                values[parts[1]] = [float(v) for v in parts[2:]]
    if proc.returncode != 0 or not values:
        tail = (proc.stderr.strip().splitlines() or ["no output"])[-1]
        return None, f"octave-cli failed (exit {proc.returncode}): {tail}"
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return PeerRun(values, cpu, octave), ""


def limit_threads(threads: int) -> None:
    """Run XLA and numpy's BLAS on ``threads`` CPU threads (and pin the process to as many
    cores), before JAX or numpy is imported, so that timings compare with single- or
    few-threaded peers (an unlimited BLAS on a pinned core makes small products ~10x slower)."""
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = str(threads)
    os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") +
                               " --xla_cpu_multi_thread_eigen=false"
                               f" intra_op_parallelism_threads={threads}")
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, set(list(os.sched_getaffinity(0))[:threads]))


def visible_gpus() -> tuple[list, str]:
    """The GPU devices JAX sees and, when there are none, why (JAX's own message)."""
    import jax

    try:
        return jax.devices("gpu"), ""
    except RuntimeError as exc:
        return [], str(exc).splitlines()[0]
