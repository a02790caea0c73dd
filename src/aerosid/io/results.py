"""Writing results to files atomically: never a half-written file when interrupted.

JSON results are laid out for reading: objects and lists holding objects one item a line,
indented; lists of numbers or strings on one line, a matrix (a list of such rows, e.g. a
time series of samples by channels) one row a line. Those lists are encoded by the C
encoder of :mod:`json` in one call each, so that a result of many series (a staged case's
every stage, 15 MB) is written in about a third of the time ``json.dumps(indent=1)`` takes
with its pure-Python encoder.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

__all__ = ["json_text", "write_bytes", "write_json", "write_text"]


def write_bytes(path, payload: bytes) -> Path:
    """Write ``payload`` to ``path`` via a temporary file in the same folder and ``os.replace``.

    The file gets the usual mode (0666 less the umask), not the 0600 of the
    temporary file.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(payload)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual file mode
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_text(path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically, see :func:`write_bytes`."""
    return write_bytes(path, text.encode("utf-8"))


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def json_text(obj, indent: int = 1) -> str:
    """``obj`` as JSON text laid out for reading (see the module's notes).

    Parameters
    ----------
    obj
        Dicts, lists and tuples of numbers, strings, booleans and None; NaN and
        infinities are refused (ValueError), as ``json.dumps(allow_nan=False)`` does.
    indent : int
        Spaces per level of objects and lists of objects.

    Returns
    -------
    str
        Text that :func:`json.loads` reads back to ``obj`` (tuples as lists).
    """
    return _layout(obj, 0, indent)


def _layout(obj, level: int, indent: int) -> str:
    inner, outer = " " * (indent * (level + 1)), " " * (indent * level)
    if isinstance(obj, dict):
        if not obj:
            return "{}"
        items = (f"{inner}{json.dumps(str(k))}: {_layout(v, level + 1, indent)}"
                 for k, v in obj.items())
        return "{\n" + ",\n".join(items) + "\n" + outer + "}"
    if not isinstance(obj, list | tuple) or not obj:
        return json.dumps(obj, allow_nan=False)
    if any(isinstance(v, dict) for v in obj):
        return _items(obj, level, indent)
    text = json.dumps(obj, allow_nan=False)
    if '"' in text or "{" in text:  # strings, or objects further in
        nested = any(isinstance(v, list | tuple) for v in obj)
        return _items(obj, level, indent) if nested else text
    if text.startswith("[[["):  # numbers three or more deep: a matrix an item
        return _items(obj, level, indent)
    if text.startswith("[["):  # a matrix of numbers: a row a line (no strings to split in)
        return "[\n" + inner + text[1:-1].replace("], [", "],\n" + inner + "[") + "\n" \
            + outer + "]"
    return text


def _items(obj, level: int, indent: int) -> str:
    """A list or tuple an item a line."""
    inner, outer = " " * (indent * (level + 1)), " " * (indent * level)
    return "[\n" + ",\n".join(inner + _layout(v, level + 1, indent) for v in obj) + "\n" \
        + outer + "]"


def write_json(path, obj) -> Path:
    """Write ``obj`` as JSON atomically, laid out by :func:`json_text`."""
    return write_text(path, json_text(obj))
