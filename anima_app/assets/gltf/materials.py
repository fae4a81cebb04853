"""Materials (base colour factor and texture with its sampler, alpha mode,
double-sidedness) and images.

``Model.images`` holds the images that a material's base-colour texture uses, decoded
(Pillow, to RGBA8): PNG and JPEG, and WebP through EXT_texture_webp. ``check_all`` also
decodes every other image whose bytes are PNG / JPEG / WebP (a broken one is refused) and
checks every texture's references and every sampler's filters and wrap modes (a value
outside glTF's lists is refused at ``/samplers/i/...`` where a texture uses the sampler,
and warned about where none does). An image comes from a data URI, a file
beside the asset, or a buffer view with a ``mimeType``. Broken references, an undecodable
image, or one over ``MAX_PIXELS`` is refused (AssetError at ``/images/i``).
"""

from __future__ import annotations

import io
import warnings

import numpy as np

from ..model import MAG_FILTERS, MIN_FILTERS, REPEAT, WRAP_MODES, Material, TextureSampler
from .accessors import AccessorReader
from .document import Document, is_non_relative, pointer

MAX_PIXELS = 1 << 26  # 8192 x 8192
IMAGE_MIME = {"image/png": "PNG", "image/jpeg": "JPEG", "image/webp": "WEBP"}
ALPHA_MODES = ("OPAQUE", "MASK", "BLEND")


class MaterialReader:
    def __init__(self, doc: Document, acc: AccessorReader):
        self.doc = doc
        self.acc = acc
        self.images: list[np.ndarray] = []
        self._image_slot: dict[int, int] = {}
        self._pixels: dict[int, np.ndarray | None] = {}

    def read_all(self) -> list[Material]:
        return [self._material(i, m) for i, m in enumerate(self.doc.items("materials"))]

    def _material(self, i: int, m: dict) -> Material:
        doc = self.doc
        w = pointer("materials", i)
        name = doc.field(m, w, "name", "string") or f"material_{i}"
        pbr = doc.field(m, w, "pbrMetallicRoughness", "object", default={})
        pw = f"{w}/pbrMetallicRoughness"
        factor = doc.field(pbr, pw, "baseColorFactor", "numbers", length=4, minimum=0.0, maximum=1.0,
                           default=[1.0, 1.0, 1.0, 1.0])
        tex_slot, sampler = None, TextureSampler()
        info = doc.field(pbr, pw, "baseColorTexture", "object")
        if info is not None:
            tw = f"{pw}/baseColorTexture"
            t = doc.ref(info, tw, "index", "textures", required=True)
            tc = doc.field(info, tw, "texCoord", "int", default=0, minimum=0)
            if tc != 0:
                doc.warn(f"{tw}/texCoord", f"texture coordinate set {tc} is not supported; TEXCOORD_0 used")
            tex_slot = self._texture(t)
            if tex_slot is not None:
                sampler = self._texture_sampler(t)
        # references of the other textures must resolve even though we do not use them
        for key, holder, hw in (("metallicRoughnessTexture", pbr, pw), ("normalTexture", m, w),
                                ("occlusionTexture", m, w), ("emissiveTexture", m, w)):
            ti = doc.field(holder, hw, key, "object")
            if ti is not None:
                doc.ref(ti, f"{hw}/{key}", "index", "textures", required=True)
        return Material(
            name=name,
            base_color=np.asarray(factor, dtype=np.float32),
            texture=tex_slot,
            double_sided=doc.field(m, w, "doubleSided", "bool", default=False),
            alpha_mode=doc.field(m, w, "alphaMode", "string", default="OPAQUE", enum=ALPHA_MODES),
            sampler=sampler,
        )

    def _texture_sampler(self, t: int) -> TextureSampler:
        si = self.doc.ref(self.doc.items("textures")[t], pointer("textures", t), "sampler", "samplers")
        return TextureSampler() if si is None else self.sampler(si)

    def sampler(self, i: int, *, used: bool = True) -> TextureSampler:
        """Sampler i, its values checked against glTF's lists: a value outside them is
        refused in a sampler the model uses, and only warned about in an unused one (as the
        validator does: a later glTF may define it)."""
        doc = self.doc
        w = pointer("samplers", i)
        s = doc.items("samplers")[i]
        if not isinstance(s, dict):
            raise doc.error(w, "sampler must be an object")
        vals = {}
        for key, allowed, default in (("magFilter", MAG_FILTERS, None), ("minFilter", MIN_FILTERS, None),
                                      ("wrapS", WRAP_MODES, REPEAT), ("wrapT", WRAP_MODES, REPEAT)):
            v = doc.field(s, w, key, "int", default=default)
            if v is not None and v not in allowed:
                if used:
                    raise doc.error(f"{w}/{key}", f"value {v} is not one of {list(allowed)}")
                doc.warn(f"{w}/{key}", f"value {v} is not one of {list(allowed)} (the sampler is unused)")
                v = default
            vals[key] = v
        return TextureSampler(mag_filter=vals["magFilter"], min_filter=vals["minFilter"], wrap_s=vals["wrapS"],
                              wrap_t=vals["wrapT"])

    def _texture(self, t: int) -> int | None:
        doc = self.doc
        tw = pointer("textures", t)
        tex = doc.items("textures")[t]
        doc.ref(tex, tw, "sampler", "samplers")
        src = doc.ref(tex, tw, "source", "images")
        ext = doc.field(tex, tw, "extensions", "object", default={})
        webp = ext.get("EXT_texture_webp")
        if isinstance(webp, dict):
            ws = doc.ref(webp, f"{tw}/extensions/EXT_texture_webp", "source", "images")
            if ws is not None:
                src = ws
        if src is None:
            doc.warn(tw, "texture has no image source we can decode; untextured")
            return None
        if src not in self._image_slot:
            rgba = self.decoded(src, required=True)
            self.images.append(rgba)
            self._image_slot[src] = len(self.images) - 1
        return self._image_slot[src]

    def check_all(self) -> None:
        """Eager checks of every texture and image (used or not): references, URIs, and
        decoding of each image whose bytes are PNG, JPEG or WebP."""
        for t, tex in enumerate(self.doc.items("textures")):
            tw = pointer("textures", t)
            self.doc.ref(tex, tw, "sampler", "samplers")
            self.doc.ref(tex, tw, "source", "images")
            ext = tex.get("extensions")
            webp = ext.get("EXT_texture_webp") if isinstance(ext, dict) else None
            if isinstance(webp, dict):
                self.doc.ref(webp, f"{tw}/extensions/EXT_texture_webp", "source", "images")
        used = {t.get("sampler") for t in self.doc.items("textures") if isinstance(t, dict)}
        for i in range(len(self.doc.items("samplers"))):
            self.sampler(i, used=i in used)
        for i in range(len(self.doc.items("images"))):
            self.decoded(i, required=False)

    def decoded(self, i: int, *, required: bool) -> np.ndarray | None:
        """RGBA8 pixels of image i (cached). An unrecognised format is refused when the image
        is ``required`` (a material uses it), else a warning and None."""
        if i in self._pixels:
            return self._pixels[i]
        doc = self.doc
        w = pointer("images", i)
        uri = doc.items("images")[i].get("uri")
        if not required and isinstance(uri, str) and is_non_relative(uri):
            doc.warn(f"{w}/uri", f"non-relative URI {uri!r} is not fetched")
            self._pixels[i] = None
            return None
        data = self._image_bytes(i)
        if not data.startswith((b"\x89PNG\r\n\x1a\n", b"\xff\xd8\xff")) and \
                not (data[:4] == b"RIFF" and data[8:12] == b"WEBP"):
            if required:
                raise doc.error(w, "image data is not PNG, JPEG or WebP")
            doc.warn(w, "image format not recognised (not PNG, JPEG or WebP); not decoded")
            self._pixels[i] = None
            return None
        rgba = self._decode(w, data)
        self._pixels[i] = rgba
        return rgba

    def _image_bytes(self, i: int) -> bytes:
        doc = self.doc
        w = pointer("images", i)
        img = doc.items("images")[i]
        uri = doc.field(img, w, "uri", "string")
        view = doc.ref(img, w, "bufferView", "bufferViews")
        mime = doc.field(img, w, "mimeType", "string")
        if (uri is None) == (view is None):
            raise doc.error(w, "an image needs exactly one of 'uri' and 'bufferView'")
        if view is not None:
            if mime is None:
                raise doc.error(w, "an image stored in a buffer view needs a mimeType")
            buf, off, length, stride = self.acc.view_info(view)
            if stride is not None:
                raise doc.error(pointer("bufferViews", view, "byteStride"),
                                "image data must not use a byteStride")
            data = doc.buffer(buf)[off:off + length]
        else:
            if uri.startswith("data:"):
                dmime = uri[5:].split(";")[0].split(",")[0]
                if dmime not in IMAGE_MIME:
                    raise doc.error(f"{w}/uri", f"image data URI has MIME type {dmime!r}; expected one of "
                                                f"{list(IMAGE_MIME)}")
            data = doc.read_uri(uri, f"{w}/uri", kind="image")
        if mime is not None and mime not in IMAGE_MIME:
            raise doc.error(f"{w}/mimeType", f"image MIME type {mime!r} is not one of {list(IMAGE_MIME)}")
        return data

    def _decode(self, w: str, data: bytes) -> np.ndarray:
        doc = self.doc
        from PIL import Image

        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error", Image.DecompressionBombWarning)
                with Image.open(io.BytesIO(data)) as im:
                    if im.format not in IMAGE_MIME.values():
                        raise doc.error(w, f"image format {im.format} is not PNG, JPEG or WebP")
                    if im.width * im.height > MAX_PIXELS:
                        raise doc.error(w, f"image is {im.width} x {im.height}, over the "
                                           f"{MAX_PIXELS}-pixel limit")
                    rgba = np.asarray(im.convert("RGBA"), dtype=np.uint8)
        except (OSError, ValueError, SyntaxError, EOFError, Image.DecompressionBombError,
                Image.DecompressionBombWarning) as exc:
            raise doc.error(w, f"image cannot be decoded ({exc})") from None
        return np.ascontiguousarray(rgba)
