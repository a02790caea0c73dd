"""Writing a run's files so that they are replaced together.

:func:`write_outputs` builds result.json, report.html and any extra files in a
hidden temporary folder inside the output folder, then moves them into place:
the previous report.html is removed first, so a report never stands beside a
newer result.json than its own (a run killed half-way leaves the old pair, or
the new result.json without a report, never a mixed pair). The temporary folder
is removed on every exit a process can handle (exceptions, Ctrl-C, SIGTERM);
one left by a killed process (SIGKILL) is removed by the next write into the
same folder.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import tempfile
import threading
from collections.abc import Callable, Mapping
from pathlib import Path

from aerosid.errors import DataFileError, OptionError

__all__ = ["RESULT_FILE", "REPORT_FILE", "write_outputs"]

RESULT_FILE = "result.json"
REPORT_FILE = "report.html"
_PREFIX = ".aerosid-tmp-"


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _remove_stale(folder: Path) -> None:
    """Temporary folders of processes that no longer run (killed before cleaning up)."""
    for tmp in folder.glob(f"{_PREFIX}*"):
        pid = tmp.name[len(_PREFIX):].split("-")[0]
        if pid.isdigit() and not _pid_alive(int(pid)):
            shutil.rmtree(tmp, ignore_errors=True)


@contextlib.contextmanager
def _sigterm_as_exit():
    """Turn SIGTERM into SystemExit while files are written, so ``finally`` runs."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        raise SystemExit(128 + signum)

    old = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def write_outputs(folder, record: Mapping, *, report: Callable[[Path], object] | None = None,
                  extra: Mapping[str, Callable[[Path], object]] | None = None) -> dict:
    """Write ``record`` as result.json (and the report and extra files) into ``folder``.

    Parameters
    ----------
    folder : str or Path
        Output folder (created when missing).
    record : mapping
        JSON-ready run record (strict JSON: no NaN).
    report : callable, optional
        ``report(path)`` writes report.html at ``path``; without it an existing
        report.html in ``folder`` is removed (it would describe another run).
    extra : mapping, optional
        File name -> ``writer(path)`` for further files of the run (e.g. cleaned data).

    Returns
    -------
    dict
        File name -> final path of every file written.

    Raises
    ------
    OptionError
        ``folder`` is an existing file.
    DataFileError
        The folder or a file cannot be written (permissions, disk full).
    """
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise OptionError(f"{folder}: the output folder is an existing file")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        _remove_stale(folder)
        return _write(folder, record, report, extra)
    except OSError as exc:
        raise DataFileError(f"{folder}: cannot write the results "
                            f"({exc.strerror or exc})") from None


def _write(folder: Path, record, report, extra) -> dict:
    from aerosid.io.results import write_json

    with _sigterm_as_exit():
        tmp = Path(tempfile.mkdtemp(dir=folder, prefix=f"{_PREFIX}{os.getpid()}-"))
        try:
            written = {RESULT_FILE: tmp / RESULT_FILE}
            write_json(written[RESULT_FILE], dict(record))
            if report is not None:
                written[REPORT_FILE] = tmp / REPORT_FILE
                report(written[REPORT_FILE])
            for name, writer in (extra or {}).items():
                written[name] = tmp / name
                writer(written[name])
            (folder / REPORT_FILE).unlink(missing_ok=True)
            final = {}
            # extra files first, then result.json, the report last
            order = [n for n in written if n not in (RESULT_FILE, REPORT_FILE)]
            for name in (*order, RESULT_FILE, REPORT_FILE):
                if name in written:
                    os.replace(written[name], folder / name)
                    final[name] = folder / name
            return final
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
