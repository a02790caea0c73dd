"""Structural check of MATLAB v5 files before :func:`scipy.io.loadmat` reads them.

scipy's compiled MAT v5 reader trusts the element headers of the file: one
changed byte (an array-flags word announcing a complex array that has no
imaginary part, say) makes it read outside its buffers and kills the process
with a segmentation fault. :func:`check_mat5` walks every element header of a
v5 file — tags, array flags, dimensions, names, the element counts of numeric,
character and sparse data (and the indices of sparse matrices), cells, structs
and objects, inside compressed elements too — and raises
:class:`~aerosid.errors.DataFileError` naming the byte offset of the first
inconsistency. It reads no numbers except sparse indices, so it costs a small
fraction of the read itself.

Function handles and opaque objects (MATLAB ``string``, ``table``) have a layout
this module does not check; :func:`check_mat5` returns False for a file holding
one, and the reader then loads it in a separate process (see
:func:`aerosid.io.matlab.load_mat_variables`). Files that are not MAT v5
(v4, v7.3/HDF5) are left to scipy, whose readers of those are pure Python.
"""

from __future__ import annotations

import math
import struct
import zlib

import numpy as np

from aerosid.errors import DataFileError

__all__ = ["check_mat5"]

# data types: bytes per item (miINT8 … miUTF32; 14 = miMATRIX, 15 = miCOMPRESSED)
_ITEM = {1: 1, 2: 1, 3: 2, 4: 2, 5: 4, 6: 4, 7: 4, 9: 8, 12: 8, 13: 8, 16: 1, 17: 2, 18: 4}
_NUMERIC = {1, 2, 3, 4, 5, 6, 7, 9, 12, 13}
_INT_DTYPE = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 12: "i8", 13: "u8"}
_MATRIX, _COMPRESSED = 14, 15
_CELL, _STRUCT, _OBJECT, _CHAR, _SPARSE = 1, 2, 3, 4, 5
_FUNCTION, _OPAQUE = 16, 17
_FLAG_BITS = 0x02 | 0x04 | 0x08  # logical, global, complex
_MAX_DEPTH = 64


class _Corrupt(Exception):
    def __init__(self, offset: int, what: str):
        super().__init__(what)
        self.offset, self.what = offset, what


class _Unchecked(Exception):
    """An element of a class whose layout is not checked here (function, opaque)."""


class _Walker:
    def __init__(self, buf: bytes, endian: str, base: int):
        self.buf, self.e, self.base = buf, endian, base

    def corrupt(self, pos: int, what: str):
        raise _Corrupt(self.base + pos, what)

    def tag(self, pos: int, end: int) -> tuple[int, int, int, int]:
        """(type, size, data start, next element) of the element at ``pos``."""
        if pos + 8 > end:
            self.corrupt(pos, "truncated element tag")
        (word,) = struct.unpack_from(self.e + "I", self.buf, pos)
        if word >> 16:  # small data element: type and size in one word, data in the next
            typ, size = word & 0xFFFF, word >> 16
            if size > 4:
                self.corrupt(pos, f"small element of {size} bytes (at most 4)")
            return typ, size, pos + 4, pos + 8
        typ, size = struct.unpack_from(self.e + "II", self.buf, pos)
        start = pos + 8
        if size > end - start:
            self.corrupt(pos, f"element of {size} bytes runs past the end of its container")
        return typ, size, start, min(start + size + (-size % 8), end)

    def data(self, pos: int, end: int, allowed, what: str) -> tuple[int, int, int, int]:
        typ, size, start, nxt = self.tag(pos, end)
        if typ not in allowed:
            self.corrupt(pos, f"{what}: data type {typ} not allowed here")
        if size % _ITEM.get(typ, 1):
            self.corrupt(pos, f"{what}: {size} bytes is not a whole number of items")
        return typ, size // _ITEM.get(typ, 1), start, nxt

    def ints(self, typ: int, count: int, start: int) -> np.ndarray:
        return np.frombuffer(self.buf, np.dtype(_INT_DTYPE[typ]).newbyteorder(self.e),
                             count, start)

    def matrix(self, pos: int, end: int, depth: int) -> int:
        """Check the miMATRIX element at ``pos``; return the position after it."""
        typ, size, start, nxt = self.tag(pos, end)
        if typ != _MATRIX:
            self.corrupt(pos, f"expected a matrix element (type 14), found type {typ}")
        if depth > _MAX_DEPTH:
            self.corrupt(pos, f"cells or structs nested deeper than {_MAX_DEPTH}")
        if size:
            self.contents(start, start + size, depth)
        return nxt

    def contents(self, pos: int, end: int, depth: int) -> None:
        typ, count, start, pos_dims = self.data(pos, end, {6}, "array flags")
        if count != 2:
            self.corrupt(pos, f"array flags of {count} words (expected 2)")
        flags, nzmax = struct.unpack_from(self.e + "II", self.buf, start)
        cls, bits = flags & 0xFF, (flags >> 8) & 0xFF
        if bits & ~_FLAG_BITS:
            self.corrupt(start, f"unknown array flag bits 0x{bits:02x}")
        if cls in (_FUNCTION, _OPAQUE):
            raise _Unchecked
        if not 1 <= cls <= 15:
            self.corrupt(start, f"unknown array class {cls}")
        complex_ = bool(bits & 0x08)
        _, n_dims, start, pos_name = self.data(pos_dims, end, {5}, "dimensions")
        if n_dims < 2:
            self.corrupt(pos_dims, f"{n_dims} dimension(s) (at least 2)")
        dims = [int(d) for d in self.ints(5, n_dims, start)]
        if min(dims) < 0:
            self.corrupt(pos_dims, f"negative dimension in {dims}")
        n = math.prod(dims)
        _, _, _, pos = self.data(pos_name, end, {1}, "array name")
        if cls in (_CELL,):
            for _ in range(n):
                pos = self.matrix(pos, end, depth + 1)
        elif cls in (_STRUCT, _OBJECT):
            if cls == _OBJECT:
                _, _, _, pos = self.data(pos, end, {1}, "class name")
            _, k, start, pos_names = self.data(pos, end, {5}, "field name length")
            if k != 1:
                self.corrupt(pos, "field name length must be one integer")
            length = int(self.ints(5, 1, start)[0])
            _, chars, _, pos = self.data(pos_names, end, {1}, "field names")
            if length <= 0 and chars or length > 0 and chars % length:
                self.corrupt(pos_names, f"{chars} field-name bytes for names of {length}")
            for _ in range(n * (chars // length if length > 0 else 0)):
                pos = self.matrix(pos, end, depth + 1)
        elif cls == _SPARSE:
            self.sparse(pos, end, dims, nzmax, complex_)
        else:
            allowed = {1, 2, 3, 4, 5, 6, 16, 17, 18} if cls == _CHAR else _NUMERIC
            for part in ("real part", "imaginary part")[:1 + complex_]:
                if pos >= end:
                    self.corrupt(pos, f"array flagged complex has no {part}"
                                 if part[0] == "i" else f"array has no {part}")
                typ, count, _, nxt = self.data(pos, end, allowed, part)
                if typ != 16 and count != n:
                    self.corrupt(pos, f"{part} has {count} values for dimensions {dims} "
                                      f"({n} values)")
                pos = nxt

    def sparse(self, pos: int, end: int, dims, nzmax: int, complex_: bool) -> None:
        if len(dims) != 2:
            self.corrupt(pos, f"sparse matrix of {len(dims)} dimensions")
        rows, cols = dims
        ityp, n_ir, ir_at, pos = self.data(pos, end, set(_INT_DTYPE), "sparse row indices")
        jtyp, n_jc, jc_at, pos = self.data(pos, end, set(_INT_DTYPE), "sparse column starts")
        if n_jc != cols + 1:
            self.corrupt(pos, f"sparse matrix with {cols} columns has {n_jc} column starts")
        jc = self.ints(jtyp, n_jc, jc_at).astype(np.int64)
        ir = self.ints(ityp, n_ir, ir_at).astype(np.int64)
        nnz = int(jc[-1]) if jc.size else 0
        if jc.size and (jc[0] != 0 or np.any(np.diff(jc) < 0) or nnz > min(n_ir, nzmax)):
            self.corrupt(jc_at, "sparse column starts not increasing within the row indices")
        if nnz and (ir[:nnz].min() < 0 or ir[:nnz].max() >= rows):
            self.corrupt(ir_at, f"sparse row index outside 0 … {rows - 1}")
        for part in ("real part", "imaginary part")[:1 + complex_]:
            _, count, _, pos = self.data(pos, end, _NUMERIC | {2}, f"sparse {part}")
            if count < nnz:
                self.corrupt(pos, f"sparse {part} has {count} values for {nnz} non-zeros")


def _walk(buf: bytes, endian: str) -> None:
    top = _Walker(buf, endian, 0)
    pos, end = 128, len(buf)
    while pos < end:
        typ, size, start, nxt = top.tag(pos, end)
        if typ == _MATRIX:
            top.matrix(pos, end, 0)
        elif typ == _COMPRESSED:
            try:
                inner = zlib.decompress(buf[start:start + size])
            except zlib.error as exc:
                raise _Corrupt(pos, f"compressed element does not decompress ({exc})") from None
            walker = _Walker(inner, endian, 0)
            try:
                walker.matrix(0, len(inner), 0)
            except _Corrupt as exc:
                raise _Corrupt(pos, f"in the compressed element: {exc.what} at byte "
                                    f"{exc.offset} of its {len(inner)} decompressed bytes"
                               ) from None
        else:
            top.corrupt(pos, f"top-level element of type {typ} (expected 14 or 15)")
        pos = start + size if typ == _COMPRESSED else nxt


def check_mat5(path, buf: bytes) -> bool:
    """Check the structure of the MAT v5 file ``path`` whose bytes are ``buf``.

    Returns
    -------
    bool
        True when every element was checked (scipy may read the file in this
        process); False when the file holds a function handle or an opaque object
        (read it in a separate process), or is not a v5 file (v4, v7.3: left to
        scipy's pure-Python readers).

    Raises
    ------
    DataFileError
        An element header is inconsistent (the message names the byte offset).
    """
    if len(buf) < 128 or buf[126:128] not in (b"IM", b"MI"):
        return True  # not a v5 header: v4 or not a MAT file (scipy's Python readers decide)
    endian = "<" if buf[126:128] == b"IM" else ">"
    (version,) = struct.unpack_from(endian + "H", buf, 124)
    if version != 0x0100:
        return True  # v7.3 (HDF5): scipy refuses it before reading
    try:
        _walk(buf, endian)
    except _Unchecked:
        return False
    except _Corrupt as exc:
        raise DataFileError(f"{path}: not a readable MATLAB file (truncated or corrupt?): "
                            f"{exc.what} at byte {exc.offset}"
                            ) from None
    return True
