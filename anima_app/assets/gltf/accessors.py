"""Accessors: typed, strided, sparse and normalized-integer views of buffer data.

``AccessorReader.read(index, where, ...)`` decodes accessor ``index`` into a numpy array
of shape (count, components) (matrices: (count, n, n), row-major numpy layout from glTF's
column-major storage). Before touching a byte it checks, naming the JSON pointer:

- componentType / type / count / normalized are legal (normalized only on 8/16-bit ints);
- byteOffset is a multiple of the component size, alone and added to the view's offset;
- the view's byteStride (4..252, multiple of 4) is at least one element; matrix columns
  are padded to 4 bytes (MAT2/MAT3 of 8/16-bit components);
- the accessor lies inside its buffer view and the view inside its buffer;
- sparse substitution: 1 <= sparse.count <= count, indices strictly increasing and < count;
- float data is finite (NaN / infinity is refused, never passed on);
- the decoded element count stays under ``MAX_COMPONENTS`` (no huge zero-filled
  allocations from an accessor without a buffer view).

``usage`` names data for which glTF forbids a byteStride (animation, IBM, index): such
data is still read with its stride, with a warning, since real exporters write it.
Decoded arrays are cached per (accessor, normalized-to-float) and read-only.
"""

from __future__ import annotations

import numpy as np

from .document import Document, pointer

COMPONENT_TYPES = {
    5120: np.dtype("<i1"),
    5121: np.dtype("<u1"),
    5122: np.dtype("<i2"),
    5123: np.dtype("<u2"),
    5125: np.dtype("<u4"),
    5126: np.dtype("<f4"),
}
COMPONENT_NAMES = {5120: "BYTE", 5121: "UNSIGNED_BYTE", 5122: "SHORT", 5123: "UNSIGNED_SHORT",
                   5125: "UNSIGNED_INT", 5126: "FLOAT"}
TYPE_SIZES = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
MATRIX_N = {"MAT2": 2, "MAT3": 3, "MAT4": 4}
SPARSE_INDEX_TYPES = (5121, 5123, 5125)
MAX_COMPONENTS = 1 << 26  # 64 Mi components per accessor (256 MiB as float32)
MAX_TOTAL_COMPONENTS = 1 << 27  # decoded over all accessors of a file (accessors may alias one view)


class AccessorInfo:
    """The checked header of an accessor (no data read yet)."""

    __slots__ = ("index", "where", "component_type", "dtype", "type", "ncomp", "count", "normalized",
                 "view", "byte_offset", "sparse", "min", "max")

    def describe(self) -> str:
        norm = " normalized" if self.normalized else ""
        return f"{self.type} {COMPONENT_NAMES[self.component_type]}{norm}"


class AccessorReader:
    def __init__(self, doc: Document):
        self.doc = doc
        self._info: dict[int, AccessorInfo] = {}
        self._data: dict[tuple[int, bool], np.ndarray] = {}
        self._views_checked: set[int] = set()
        self._views: dict[int, tuple] = {}
        self._decoded = 0
        self._stride_warned: set[tuple[int, str]] = set()

    # -- header -----------------------------------------------------------------------
    def info(self, index: int) -> AccessorInfo:
        got = self._info.get(index)
        if got is not None:
            return got
        doc = self.doc
        where = pointer("accessors", index)
        a = doc.items("accessors")[index]
        inf = AccessorInfo()
        inf.index, inf.where = index, where
        inf.component_type = doc.field(a, where, "componentType", "int", required=True,
                                       enum=tuple(COMPONENT_TYPES))
        inf.dtype = COMPONENT_TYPES[inf.component_type]
        inf.type = doc.field(a, where, "type", "string", required=True, enum=tuple(TYPE_SIZES))
        inf.ncomp = TYPE_SIZES[inf.type]
        inf.count = doc.field(a, where, "count", "int", required=True, minimum=1)
        if inf.count * inf.ncomp > MAX_COMPONENTS:
            raise doc.error(f"{where}/count", f"{inf.count} x {inf.ncomp} components exceed the "
                                              f"{MAX_COMPONENTS}-component limit")
        inf.normalized = doc.field(a, where, "normalized", "bool", default=False)
        if inf.normalized and inf.component_type not in (5120, 5121, 5122, 5123):
            raise doc.error(f"{where}/normalized", f"only 8- and 16-bit integer accessors may be normalized, "
                                                   f"not {COMPONENT_NAMES[inf.component_type]}")
        inf.view = doc.ref(a, where, "bufferView", "bufferViews")
        inf.byte_offset = doc.field(a, where, "byteOffset", "int", default=0, minimum=0)
        if inf.view is None and "byteOffset" in a:
            raise doc.error(f"{where}/byteOffset", "byteOffset is set but the accessor has no bufferView")
        size = inf.dtype.itemsize
        if inf.byte_offset % size:
            raise doc.error(f"{where}/byteOffset", f"byteOffset {inf.byte_offset} is not a multiple of the "
                                                   f"component size {size}")
        for key in ("min", "max"):
            v = doc.field(a, where, key, "numbers", length=inf.ncomp)
            setattr(inf, key, None if v is None else np.asarray(v))
        inf.sparse = doc.field(a, where, "sparse", "object")
        if inf.view is None and inf.sparse is None:
            pass  # all zeros (glTF: "When undefined, the accessor MUST be initialized with zeros")
        self._info[index] = inf
        return inf

    def check_bounds(self, index: int) -> None:
        """Warn when the declared min / max differ from the data (the data is what is used)."""
        inf = self.info(index)
        if (inf.min is None and inf.max is None) or not self.has_data(index):
            return
        raw = self.read(index, normalize=False).reshape(inf.count, -1).astype(np.float64)
        if inf.type in MATRIX_N:  # min / max are listed column-major, like the data in the file
            n = MATRIX_N[inf.type]
            raw = np.swapaxes(raw.reshape(inf.count, n, n), 1, 2).reshape(inf.count, -1)
        for key, got in (("min", raw.min(axis=0)), ("max", raw.max(axis=0))):
            want = getattr(inf, key)
            if want is None:
                continue
            if inf.dtype.kind == "f":
                with np.errstate(over="ignore"):  # a bound beyond float32 becomes inf: a mismatch
                    want = want.astype(inf.dtype).astype(np.float64)
            if np.any(np.abs(got - want) > 1e-6 * np.maximum(1.0, np.abs(want))):
                self.doc.warn(f"{inf.where}/{key}", f"declared {key} {want.tolist()} differs from the data's "
                                                    f"{got.tolist()} (the data is used)")

    def has_data(self, index: int) -> bool:
        """False for a placeholder accessor (no bufferView, no sparse: all zeros by glTF's rule)."""
        inf = self.info(index)
        return inf.view is not None or inf.sparse is not None

    # -- data -------------------------------------------------------------------------
    def read(self, index: int, *, normalize: bool = True, usage: str = "vertex") -> np.ndarray:
        """Decoded accessor data: (count, ncomp), or (count, n, n) for matrices.

        normalize: convert normalized integers to float32 in [-1, 1] / [0, 1] (glTF rule).
        usage: "vertex" (byteStride allowed), or "animation" / "ibm" / "index", for which glTF
        forbids a byteStride (still read, with a warning).
        """
        inf = self.info(index)
        key = (index, normalize and inf.normalized)
        got = self._data.get(key)
        if got is not None:
            return got
        doc = self.doc
        self._decoded += inf.count * inf.ncomp
        if self._decoded > MAX_TOTAL_COMPONENTS:
            raise doc.error(inf.where, f"decoding this accessor takes the file over {MAX_TOTAL_COMPONENTS} "
                                       "decoded components in all")
        if inf.view is not None:
            base = self._read_view(inf, usage)
        else:
            base = np.zeros((inf.count,) + self._shape(inf), dtype=inf.dtype)
        if inf.sparse is not None:
            base = self._apply_sparse(inf, base)
        if inf.dtype.kind == "f" and not np.all(np.isfinite(base)):
            bad = int(np.nonzero(~np.isfinite(base.reshape(inf.count, -1)).all(axis=1))[0][0])
            raise doc.error(inf.where, f"element {bad} is not a finite number (NaN or infinity)")
        if normalize and inf.normalized:
            base = dequantize(base)
        base.setflags(write=False)
        self._data[key] = base
        return base

    def _shape(self, inf: AccessorInfo) -> tuple[int, ...]:
        n = MATRIX_N.get(inf.type)
        return (n, n) if n else (inf.ncomp,)

    def element_size(self, inf: AccessorInfo) -> tuple[int, int]:
        """(bytes per element including matrix column padding, bytes per column)."""
        c = inf.dtype.itemsize
        n = MATRIX_N.get(inf.type)
        if n is None:
            return inf.ncomp * c, inf.ncomp * c
        col = -(-n * c // 4) * 4
        return col * n, col

    def view_info(self, view: int) -> tuple[int, int, int, int | None]:
        """(buffer, byteOffset, byteLength, byteStride) of a checked buffer view."""
        got = self._views.get(view)
        if got is not None:
            return got
        doc = self.doc
        where = pointer("bufferViews", view)
        v = doc.items("bufferViews")[view]
        buf = doc.ref(v, where, "buffer", "buffers", required=True)
        off = doc.field(v, where, "byteOffset", "int", default=0, minimum=0)
        length = doc.field(v, where, "byteLength", "int", required=True, minimum=1)
        stride = doc.field(v, where, "byteStride", "int", minimum=4, maximum=252)
        if stride is not None and stride % 4:
            raise doc.error(f"{where}/byteStride", f"byteStride {stride} is not a multiple of 4")
        target = doc.field(v, where, "target", "int", enum=(34962, 34963))
        if stride is not None and target == 34963:
            raise doc.error(f"{where}/byteStride",
                            "an index buffer view (target 34963) must not have a byteStride")
        if stride is not None and stride > length:
            raise doc.error(f"{where}/byteStride",
                            f"byteStride {stride} is larger than the view ({length} bytes)")
        if view not in self._views_checked:
            blen = doc.field(doc.items("buffers")[buf], pointer("buffers", buf), "byteLength", "int",
                             required=True, minimum=1)
            if off + length > blen:
                raise doc.error(where, f"bytes {off}..{off + length} run past the end of buffer {buf} "
                                       f"({blen} bytes)")
            self._views_checked.add(view)
        self._views[view] = (buf, off, length, stride)
        return buf, off, length, stride

    def check_layout(self, index: int, usage: str = "vertex") -> None:
        """Every structural rule of accessor ``index`` (no data read): alignment, stride,
        bounds inside its buffer view, and the sparse substitution's own layout."""
        inf = self.info(index)
        if inf.view is not None:
            self._layout(inf, usage)
        if inf.sparse is not None:
            self._sparse_layout(inf)

    def _layout(self, inf: AccessorInfo, usage: str) -> tuple[int, int, int, int]:
        """(buffer, start byte, step, column bytes) of a checked view-backed accessor."""
        doc = self.doc
        buf, voff, vlen, stride = self.view_info(inf.view)
        vwhere = pointer("bufferViews", inf.view)
        esize, colsize = self.element_size(inf)
        c = inf.dtype.itemsize
        if stride is not None and usage != "vertex" and (inf.view, usage) not in self._stride_warned:
            # glTF forbids a byteStride here, but strided data still decodes unambiguously (and
            # exporters such as blendergltf write one equal to the element size): accept, warn once
            self._stride_warned.add((inf.view, usage))
            what = {"animation": "animation sampler", "ibm": "inverse bind matrix", "index": "index"}[usage]
            doc.warn(f"{vwhere}/byteStride", f"{what} data should be tightly packed, but the buffer view has "
                                             f"byteStride {stride} (read with that stride)")
        n = MATRIX_N.get(inf.type)
        if n is not None and inf.byte_offset % 4:
            raise doc.error(f"{inf.where}/byteOffset", f"a matrix accessor's byteOffset ({inf.byte_offset}) "
                                                       "must be a multiple of 4")
        if (voff + inf.byte_offset) % c:
            raise doc.error(f"{inf.where}/byteOffset",
                            f"data starts at buffer byte {voff + inf.byte_offset}, "
                            f"not a multiple of the component size {c}")
        step = stride if stride is not None else esize
        if step < esize:
            raise doc.error(f"{vwhere}/byteStride", f"byteStride {step} is smaller than one element of "
                                                    f"accessor {inf.index} ({esize} bytes)")
        last = esize if n is None else (n - 1) * colsize + n * c  # no padding after the last column
        need = inf.byte_offset + step * (inf.count - 1) + last
        if need > vlen:
            raise doc.error(inf.where, f"{inf.count} elements of {esize} bytes (stride {step}) from "
                                       f"byteOffset {inf.byte_offset} need {need} bytes, but buffer view "
                                       f"{inf.view} has {vlen}")
        return buf, voff + inf.byte_offset, step, colsize

    def _read_view(self, inf: AccessorInfo, usage: str) -> np.ndarray:
        buf, start, step, colsize = self._layout(inf, usage)
        data = self.doc.buffer(buf)
        c = inf.dtype.itemsize
        n = MATRIX_N.get(inf.type)
        if n is None:
            arr = np.ndarray((inf.count, inf.ncomp), dtype=inf.dtype, buffer=data, offset=start,
                             strides=(step, c))
            return np.array(arr)
        # columns (padded to 4 bytes) then rows: (count, col, row) -> numpy (count, row, col)
        arr = np.ndarray((inf.count, n, n), dtype=inf.dtype, buffer=data, offset=start,
                         strides=(step, colsize, c))
        return np.ascontiguousarray(np.swapaxes(arr, 1, 2))

    def _sparse_layout(self, inf: AccessorInfo):
        """Checked sparse parts: (count, (indices view, byte, dtype), (values view, byte))."""
        doc = self.doc
        sw = f"{inf.where}/sparse"
        sp = inf.sparse
        count = doc.field(sp, sw, "count", "int", required=True, minimum=1)
        if count > inf.count:
            raise doc.error(f"{sw}/count", f"sparse count {count} exceeds the accessor count {inf.count}")
        ind = doc.field(sp, sw, "indices", "object", required=True)
        val = doc.field(sp, sw, "values", "object", required=True)
        iw, vw = f"{sw}/indices", f"{sw}/values"
        ict = doc.field(ind, iw, "componentType", "int", required=True, enum=SPARSE_INDEX_TYPES)
        esize, _ = self.element_size(inf)
        if MATRIX_N.get(inf.type) and esize != inf.ncomp * inf.dtype.itemsize:
            raise doc.error(vw, "sparse matrices with padded columns are not supported")
        ilay = self._packed_layout(ind, iw, COMPONENT_TYPES[ict], count, 1)
        vlay = self._packed_layout(val, vw, inf.dtype, count, inf.ncomp)
        return count, ilay, vlay, iw

    def _apply_sparse(self, inf: AccessorInfo, base: np.ndarray) -> np.ndarray:
        doc = self.doc
        count, ilay, vlay, iw = self._sparse_layout(inf)
        idx = self._packed(ilay, count, 1)[:, 0].astype(np.int64)
        if np.any(np.diff(idx) <= 0):
            k = int(np.nonzero(np.diff(idx) <= 0)[0][0]) + 1
            raise doc.error(iw, f"sparse index {k} ({idx[k]}) does not increase strictly")
        if idx[-1] >= inf.count:
            raise doc.error(iw, f"sparse index {int(idx[-1])} is out of range (accessor count {inf.count})")
        vals = self._packed(vlay, count, inf.ncomp)
        n = MATRIX_N.get(inf.type)
        if n:
            vals = np.swapaxes(vals.reshape(count, n, n), 1, 2)
        out = np.array(base)
        out[idx] = vals.reshape((count,) + self._shape(inf))
        return out

    def _packed_layout(self, obj: dict, where: str, dtype: np.dtype, count: int, ncomp: int):
        """(buffer, start byte, dtype) of a checked, tightly packed sparse indices / values part."""
        doc = self.doc
        view = doc.ref(obj, where, "bufferView", "bufferViews", required=True)
        off = doc.field(obj, where, "byteOffset", "int", default=0, minimum=0)
        buf, voff, vlen, stride = self.view_info(view)
        if stride is not None:
            raise doc.error(pointer("bufferViews", view, "byteStride"),
                            "sparse indices / values must use a buffer view without byteStride")
        if (voff + off) % dtype.itemsize:
            raise doc.error(f"{where}/byteOffset", f"data starts at buffer byte {voff + off}, not a multiple "
                                                   f"of the component size {dtype.itemsize}")
        need = off + count * ncomp * dtype.itemsize
        if need > vlen:
            raise doc.error(where, f"{count} elements need {need} bytes, but buffer view {view} has {vlen}")
        return buf, voff + off, dtype

    def _packed(self, layout, count: int, ncomp: int) -> np.ndarray:
        buf, start, dtype = layout
        flat = np.frombuffer(self.doc.buffer(buf), dtype=dtype, count=count * ncomp, offset=start)
        return flat.reshape(count, ncomp).copy()


def dequantize(a: np.ndarray) -> np.ndarray:
    """glTF normalized integers to float32: unsigned c / (2^n - 1), signed max(c / (2^(n-1) - 1), -1)."""
    info = np.iinfo(a.dtype)
    f = a.astype(np.float32) / np.float32(info.max)
    if info.min < 0:
        f = np.maximum(f, np.float32(-1.0))
    return f
