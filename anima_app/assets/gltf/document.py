"""The glTF container: GLB chunks or .gltf JSON, the JSON root, buffers and URIs.

``Document`` is the parsed file before any interpretation. It knows where every value
came from, so every problem is an ``AssetError(file, json_pointer, problem)``:

- GLB: header (magic, version 2, total length), chunks (8-byte headers, 4-byte aligned
  lengths, JSON first, at most one JSON and one BIN chunk, BIN second). Byte-level
  problems are reported at ``byte N``.
- JSON: UTF-8 without BOM, no NaN / Infinity / overflowing numbers, an object at the root.
- Typed field access (``field``, ``ref``, ``items``): each checks the JSON type, range and
  reference target and names the pointer (``/nodes/3/children/1``) when it is wrong.
- Buffers are resolved lazily, the first time an accessor or image needs them: the GLB
  BIN chunk, a base64 ``data:`` URI, or a file beside the asset (relative URIs only; a
  non-relative URI is refused, never fetched). An external file must be a regular file
  at least ``byteLength`` long; only ``byteLength`` bytes are read.
"""

from __future__ import annotations

import base64
import binascii
import json
import math
import os
import re
import struct
from pathlib import Path
from urllib.parse import unquote, unquote_to_bytes

from ...errors import AssetError

GLB_MAGIC = b"glTF"
CHUNK_JSON = 0x4E4F534A
CHUNK_BIN = 0x004E4942

COLLECTIONS = ("accessors", "animations", "buffers", "bufferViews", "cameras", "images", "materials",
               "meshes", "nodes", "samplers", "scenes", "skins", "textures")
MAX_ITEMS = 1 << 16  # per top-level array (and animation channels in all): characters have thousands
MAX_FILE_BYTES = 1 << 30  # 1 GiB: refuse anything larger before reading it
_SCHEME = re.compile(r"^[A-Za-z][A-Za-z0-9+.\-]*:")
BUFFER_MIME = ("application/octet-stream", "application/gltf-buffer")


def pointer(*parts) -> str:
    """A JSON pointer (RFC 6901) from path parts: pointer("nodes", 3, "a/b") -> /nodes/3/a~1b."""
    return "/" + "/".join(map(_esc, parts)) if parts else ""


def _finite_float(text: str) -> float:
    v = float(text)
    if not math.isfinite(v):
        raise ValueError(f"number {text} is out of double-precision range")
    return v


def _no_constant(name: str):
    raise ValueError(f"{name} is not valid JSON")


class Document:
    """A parsed glTF file: JSON root, optional GLB BIN chunk, lazily resolved buffers."""

    def __init__(self, path: Path, root: dict, bin_chunk: bytes | None, is_glb: bool):
        self.path = path
        self.base_dir = path.parent
        self.root = root
        self.bin_chunk = bin_chunk
        self.is_glb = is_glb
        self.warnings: list[str] = []
        self._buffers: dict[int, bytes] = {}
        self._items: dict[str, list] = {}

    # -- errors -----------------------------------------------------------------------
    def error(self, where: str, problem: str) -> AssetError:
        return AssetError(self.path, where, problem)

    def warn(self, where: str, problem: str) -> None:
        self.warnings.append(f"{where or '/'}: {problem}")

    # -- typed access -----------------------------------------------------------------
    def items(self, name: str) -> list[dict]:
        """Top-level array ``name`` (``nodes``, ``accessors`` ...) of objects; [] if absent."""
        got = self._items.get(name)
        if got is not None:
            return got
        v = self.root.get(name)
        if v is None:
            got = []
        elif not isinstance(v, list):
            raise self.error(pointer(name), f"must be an array, got {_kind(v)}")
        elif len(v) > MAX_ITEMS:
            raise self.error(pointer(name), f"{len(v)} {name} are more than the {MAX_ITEMS} supported")
        else:
            for i, x in enumerate(v):
                if not isinstance(x, dict):
                    raise self.error(pointer(name, i), f"must be an object, got {_kind(x)}")
            got = v
        self._items[name] = got
        return got

    def field(self, obj: dict, where: str, key: str, kind: str, *, required: bool = False,
              default=None, minimum=None, maximum=None, enum=None, length=None):
        """Value of ``obj[key]`` checked against ``kind``.

        kind: int, number, string, bool, object, array, ints, numbers (arrays of those).
        Ranges apply to numbers and to each element of ints/numbers; ``length`` is an
        exact length or a (min, max) pair for arrays.
        """
        v = obj.get(key)
        if v is None and not required:
            return default
        if key not in obj:
            raise self.error(where or "/", f"required property {key!r} is missing")
        at = f"{where}/{_esc(key)}"
        if kind == "int":
            v = self._int(v, at)
        elif kind == "number":
            v = self._num(v, at)
        elif kind == "string":
            if not isinstance(v, str):
                raise self.error(at, f"must be a string, got {_kind(v)}")
        elif kind == "bool":
            if not isinstance(v, bool):
                raise self.error(at, f"must be a boolean, got {_kind(v)}")
        elif kind == "object":
            if not isinstance(v, dict):
                raise self.error(at, f"must be an object, got {_kind(v)}")
        elif kind in ("array", "ints", "numbers"):
            if not isinstance(v, list):
                raise self.error(at, f"must be an array, got {_kind(v)}")
            if length is not None:
                lo, hi = (length, length) if isinstance(length, int) else length
                if not lo <= len(v) <= hi:
                    want = f"{lo}" if lo == hi else f"{lo}..{hi}"
                    raise self.error(at, f"must have {want} elements, has {len(v)}")
            plain = all(type(x) is int or type(x) is float for x in v)  # fast path, no bools
            if kind == "ints":
                if plain and all(type(x) is int and -(2**53) <= x <= 2**53 for x in v):
                    v = list(v)
                else:
                    v = [self._int(x, f"{at}/{i}") for i, x in enumerate(v)]
            elif kind == "numbers":
                if plain:
                    v = [float(x) for x in v]
                    if not all(map(math.isfinite, v)):
                        bad = next(i for i, x in enumerate(v) if not math.isfinite(x))
                        raise self.error(f"{at}/{bad}", "number is not finite")
                else:
                    v = [self._num(x, f"{at}/{i}") for i, x in enumerate(v)]
        else:  # pragma: no cover - programming error
            raise ValueError(kind)
        vals = v if kind in ("ints", "numbers") else ([v] if kind in ("int", "number") else [])
        for i, x in enumerate(vals):
            p = f"{at}/{i}" if kind in ("ints", "numbers") else at
            if minimum is not None and x < minimum:
                raise self.error(p, f"value {x} is below the minimum {minimum}")
            if maximum is not None and x > maximum:
                raise self.error(p, f"value {x} is above the maximum {maximum}")
        if enum is not None and v not in enum:
            raise self.error(at, f"value {v!r} is not one of {list(enum)}")
        return v

    def ref(self, obj: dict, where: str, key: str, collection: str, *, required: bool = False) -> int | None:
        """A reference ``obj[key]`` to an element of top-level array ``collection``."""
        i = self.field(obj, where, key, "int", required=required)
        if i is None:
            return None
        return self.check_ref(i, f"{where}/{_esc(key)}", collection)

    def check_ref(self, i: int, at: str, collection: str) -> int:
        n = len(self.items(collection))
        if not 0 <= i < n:
            raise self.error(at, f"refers to {collection}[{i}], which does not exist ({n} defined)")
        return i

    def _int(self, v, at: str) -> int:
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise self.error(at, f"must be an integer, got {_kind(v)}")
        if isinstance(v, float):
            if not v.is_integer():
                raise self.error(at, f"must be an integer, got {v}")
            v = int(v)
        if abs(v) > 2**53:
            raise self.error(at, f"integer {v} is out of range")
        return v

    def _num(self, v, at: str) -> float:
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise self.error(at, f"must be a number, got {_kind(v)}")
        v = float(v)
        if not math.isfinite(v):
            raise self.error(at, "number is not finite")
        return v

    # -- buffers ----------------------------------------------------------------------
    def buffer(self, index: int) -> bytes:
        """The bytes of buffer ``index`` (exactly ``byteLength`` of them), resolved once."""
        got = self._buffers.get(index)
        if got is not None:
            return got
        where = pointer("buffers", index)
        b = self.items("buffers")[index]
        length = self.field(b, where, "byteLength", "int", required=True, minimum=1)
        uri = self.field(b, where, "uri", "string")
        if uri is None:
            if not self.is_glb or index != 0:
                raise self.error(where, "buffer has no uri and is not the GLB-stored buffer 0")
            if self.bin_chunk is None:
                raise self.error(where, "buffer 0 refers to the GLB BIN chunk, but the file has none")
            data = self.bin_chunk
            if len(data) < length:
                raise self.error(f"{where}/byteLength",
                                 f"declares {length} bytes but the GLB BIN chunk holds {len(data)}")
            if len(data) - length > 3:
                self.warn(f"{where}/byteLength",
                          f"GLB BIN chunk is {len(data) - length} bytes longer than the buffer")
        else:
            data = self.read_uri(uri, f"{where}/uri", max_bytes=length, kind="buffer")
            if len(data) < length:
                raise self.error(f"{where}/byteLength",
                                 f"declares {length} bytes but the data holds {len(data)}")
        data = bytes(memoryview(data)[:length])
        self._buffers[index] = data
        return data

    def check_structure(self) -> None:
        """Top-level collections are arrays of objects; every ``extensions`` value is an object;
        extensions used but not declared in ``extensionsUsed`` are listed as warnings."""
        for name in COLLECTIONS:
            self.items(name)
        used = self.root.get("extensionsUsed") if isinstance(self.root.get("extensionsUsed"), list) else []
        undeclared: set[str] = set()
        # (value, path as a tuple of keys): the pointer string is only built for an error
        stack: list[tuple[object, tuple]] = [(self.root, ())]
        while stack:
            v, at = stack.pop()
            if isinstance(v, dict):
                ext = v.get("extensions")
                if ext is not None or "extensions" in v:
                    if not isinstance(ext, dict):
                        raise self.error(pointer(*at, "extensions"), f"must be an object, got {_kind(ext)}")
                    for e, ev in ext.items():
                        if not isinstance(ev, dict):
                            raise self.error(pointer(*at, "extensions", e),
                                             f"extension {e} must be an object, got {_kind(ev)}")
                    undeclared.update(e for e in ext if e not in used)
                stack.extend((x, at + (k,)) for k, x in v.items()
                             if k != "extras" and isinstance(x, dict | list))
            else:
                stack.extend((x, at + (i,)) for i, x in enumerate(v) if isinstance(x, dict | list))
        for e in sorted(undeclared):
            self.warn("/extensionsUsed", f"extension {e} is used but not declared in extensionsUsed")

    def check_buffer(self, index: int) -> None:
        """Eager check of a buffer: resolve its data now, except for a buffer without data
        (no uri outside a GLB's buffer 0: a placeholder) or with a non-relative URI, which
        are only an error if something uses them."""
        where = pointer("buffers", index)
        b = self.items("buffers")[index]
        self.field(b, where, "byteLength", "int", required=True, minimum=1)
        uri = self.field(b, where, "uri", "string")
        if uri is None and not (self.is_glb and index == 0):
            self.warn(where, "buffer has no uri (a placeholder without data)")
        elif uri is not None and is_non_relative(uri):
            self.warn(f"{where}/uri", f"non-relative URI {uri!r} is not fetched")
        else:
            self.buffer(index)

    def buffer_available(self, index: int) -> bool:
        """False for a placeholder buffer (no data) or one behind a non-relative URI."""
        uri = self.items("buffers")[index].get("uri")
        if uri is None:
            return self.is_glb and index == 0
        return not (isinstance(uri, str) and is_non_relative(uri))

    def read_uri(self, uri: str, where: str, *, max_bytes: int | None = None, kind: str = "buffer") -> bytes:
        """Bytes of a data URI or of a relative file URI (never fetched from a network)."""
        if uri.startswith("data:"):
            head, sep, payload = uri[5:].partition(",")
            if not sep:
                raise self.error(where, "data URI has no ',' before its payload")
            parts = head.split(";")
            mime = parts[0]
            for k, par in enumerate(parts[1:], 1):
                last = k == len(parts) - 1
                if not (par == "base64" and last) and not re.fullmatch(r"[^=\s]+=[^=\s]*", par):
                    raise self.error(where, f"data URI parameter {par!r} is malformed")
            if kind == "buffer" and mime not in BUFFER_MIME:
                raise self.error(where, f"buffer data URI has MIME type {mime!r}; expected one of "
                                        f"{list(BUFFER_MIME)}")
            if "base64" not in parts[1:]:  # plain, percent-encoded bytes
                return unquote_to_bytes(payload)
            if max_bytes is not None and len(payload) > 4 * ((max_bytes + 2) // 3) + 4:
                raise self.error(where, f"data URI holds more than the declared {max_bytes} bytes")
            try:
                return base64.b64decode(payload, validate=True)
            except (binascii.Error, ValueError) as exc:
                raise self.error(where, f"data URI is not valid base64 ({exc})") from None
        if is_non_relative(uri):
            raise self.error(where, f"URI {uri!r} is not relative; only data URIs and files beside the "
                                    "asset are read (nothing is fetched)")
        if not uri or uri.startswith("#") or ":" in uri.split("/")[0]:
            raise self.error(where, f"URI {uri!r} is not a valid relative URI")
        rel = unquote(uri.split("#")[0].split("?")[0])
        target = (self.base_dir / rel)
        try:
            st = target.stat()
        except OSError as exc:
            raise self.error(where, f"cannot read {rel!r} beside the asset ({exc.strerror or exc})") from None
        if not os.path.isfile(target):
            raise self.error(where, f"{rel!r} is not a regular file")
        if st.st_size > MAX_FILE_BYTES:
            raise self.error(where, f"{rel!r} is {st.st_size} bytes, over the {MAX_FILE_BYTES}-byte limit")
        if max_bytes is not None and st.st_size < max_bytes:
            raise self.error(where.rsplit("/", 1)[0] + "/byteLength",
                             f"declares {max_bytes} bytes but {rel!r} holds {st.st_size}")
        try:
            with open(target, "rb") as fh:
                return fh.read(max_bytes if max_bytes is not None else -1)
        except OSError as exc:
            raise self.error(where, f"cannot read {rel!r} ({exc.strerror or exc})") from None


def is_non_relative(uri: str) -> bool:
    """True for a URI with a scheme (http:, file: ...) or an absolute path."""
    return bool(_SCHEME.match(uri) and not uri.startswith("data:")) or uri.startswith(("/", "\\")) \
        or bool(re.match(r"^[A-Za-z]:[\\/]", uri))


def _esc(key) -> str:
    key = str(key)
    return key.replace("~", "~0").replace("/", "~1") if ("~" in key or "/" in key) else key


def _kind(v) -> str:
    if v is None:
        return "null"
    return {bool: "a boolean", int: "a number", float: "a number", str: "a string",
            list: "an array", dict: "an object"}.get(type(v), type(v).__name__)


def parse_json(path: Path, data: bytes, where_base: int = 0):
    """JSON text (bytes) to Python objects, refusing what glTF forbids; errors at ``byte N``."""
    if data.startswith(b"\xef\xbb\xbf"):
        raise AssetError(path, f"byte {where_base}",
                         "JSON starts with a byte order mark (BOM), which glTF forbids")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise AssetError(path, f"byte {where_base + exc.start}", "JSON is not valid UTF-8") from None
    try:
        value = json.loads(text, parse_float=_finite_float, parse_constant=_no_constant)
    except json.JSONDecodeError as exc:
        raise AssetError(path, f"byte {where_base + exc.pos} (line {exc.lineno}, column {exc.colno})",
                         f"invalid JSON: {exc.msg}") from None
    except RecursionError:
        raise AssetError(path, f"byte {where_base}", "invalid JSON: nested too deeply") from None
    except ValueError as exc:
        raise AssetError(path, f"byte {where_base}", f"invalid JSON: {exc}") from None
    return value


def parse_glb(path: Path, data: bytes) -> tuple[bytes, bytes | None, list[str]]:
    """The JSON and BIN chunks of a GLB file; every container rule is checked."""
    warnings: list[str] = []

    def fail(offset: int, problem: str) -> AssetError:
        return AssetError(path, f"byte {offset}", problem)

    if len(data) < 12:
        raise fail(len(data), f"GLB header needs 12 bytes, the file has {len(data)}")
    magic, version, length = struct.unpack_from("<4sII", data, 0)
    if magic != GLB_MAGIC:
        raise fail(0, f"not a GLB file (magic {magic!r}, expected b'glTF')")
    if version != 2:
        raise fail(4, f"GLB version {version} is not supported (only 2)")
    if length != len(data):
        if length > len(data) or length < 12:
            raise fail(8, f"GLB header says {length} bytes, the file has {len(data)}")
        warnings.append(f"byte {length}: {len(data) - length} bytes after the end of the GLB are ignored")
    if length < 20:
        raise fail(8, f"GLB length {length} leaves no room for a JSON chunk")
    pos = 12
    json_chunk = bin_chunk = None
    n = 0
    while pos < length:
        if pos + 8 > length:
            raise fail(pos, "GLB chunk header is truncated")
        clen, ctype = struct.unpack_from("<II", data, pos)
        if clen % 4:
            raise fail(pos, f"GLB chunk length {clen} is not a multiple of 4")
        start = pos + 8
        if start + clen > length:
            raise fail(pos, f"GLB chunk of {clen} bytes runs past the end of the file ({length} bytes)")
        body = data[start:start + clen]
        if n == 0 and ctype != CHUNK_JSON:
            raise fail(pos + 4, f"the first GLB chunk must be JSON (type 0x{CHUNK_JSON:08X}), "
                                f"got 0x{ctype:08X}")
        if ctype == CHUNK_JSON:
            if json_chunk is not None:
                raise fail(pos, "GLB has a second JSON chunk")
            if clen == 0:
                raise fail(pos, "GLB JSON chunk is empty")
            json_chunk = (start, body)
        elif ctype == CHUNK_BIN:
            if bin_chunk is not None:
                raise fail(pos, "GLB has a second BIN chunk")
            if n != 1:
                raise fail(pos, "GLB BIN chunk must directly follow the JSON chunk")
            bin_chunk = body
        else:
            warnings.append(f"byte {pos}: unknown GLB chunk type 0x{ctype:08X} ignored")
        pos = start + clen
        n += 1
    assert json_chunk is not None
    return json_chunk, bin_chunk, warnings


def read_document(path: str | Path) -> Document:
    """Parse ``path`` (.gltf or .glb, told apart by the GLB magic) into a Document."""
    path = Path(path)
    try:
        st = path.stat()
        if not os.path.isfile(path):
            raise AssetError(path, "/", "not a regular file")
        if st.st_size > MAX_FILE_BYTES:
            raise AssetError(path, "/", f"file is {st.st_size} bytes, over the {MAX_FILE_BYTES}-byte limit")
        data = path.read_bytes()
    except OSError as exc:
        raise AssetError(path, "/", f"cannot read the file ({exc.strerror or exc})") from None
    if data[:4] == GLB_MAGIC:
        (json_start, json_bytes), bin_chunk, warnings = parse_glb(path, data)
        root = parse_json(path, json_bytes.rstrip(b" \t\r\n\x00"), json_start)
        is_glb = True
    else:
        root = parse_json(path, data)
        bin_chunk, warnings, is_glb = None, [], False
    if not isinstance(root, dict):
        raise AssetError(path, "/", f"the JSON root must be an object, got {_kind(root)}")
    doc = Document(path, root, bin_chunk, is_glb)
    doc.warnings.extend(warnings)
    _check_asset(doc)
    return doc


def _check_asset(doc: Document) -> None:
    asset = doc.field(doc.root, "", "asset", "object", required=True)
    version = doc.field(asset, "/asset", "version", "string", required=True)
    m = re.fullmatch(r"(0|[1-9]\d*)\.(0|[1-9]\d*)", version)
    if not m:
        raise doc.error("/asset/version", f"version {version!r} is not of the form MAJOR.MINOR")
    if m.group(1) != "2":
        raise doc.error("/asset/version", f"glTF version {version} is not supported (only 2.x)")
    minv = doc.field(asset, "/asset", "minVersion", "string")
    if minv is not None:
        mm = re.fullmatch(r"(0|[1-9]\d*)\.(0|[1-9]\d*)", minv)
        if not mm:
            raise doc.error("/asset/minVersion", f"minVersion {minv!r} is not of the form MAJOR.MINOR")
        if (int(mm.group(1)), int(mm.group(2))) > (int(m.group(1)), int(m.group(2))):
            raise doc.error("/asset/minVersion", f"minVersion {minv} is greater than version {version}")
        if mm.group(1) != "2" or mm.group(2) != "0":
            raise doc.error("/asset/minVersion", f"the asset requires glTF {minv}; only 2.0 is supported")
