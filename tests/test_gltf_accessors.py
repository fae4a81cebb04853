"""Unit tests of the glTF reader's lower layers: accessors (typed, strided, sparse,
normalized, matrices, alignment, bounds), the container and JSON, URIs, the node graph
and skin influences. Each builds a tiny file and checks the decoded arrays or the exact
AssetError (file, JSON pointer, problem)."""

from __future__ import annotations

import base64
import json
import struct

import numpy as np
import pytest

from anima_app.assets.gltf import load_gltf
from anima_app.assets.gltf.accessors import AccessorReader
from anima_app.assets.gltf.document import read_document
from anima_app.errors import AssetError


class Blob:
    """Builds a buffer, its views and accessors for a test file."""

    def __init__(self):
        self.data = bytearray()
        self.views: list[dict] = []
        self.accessors: list[dict] = []

    def view(self, raw: bytes, *, stride: int | None = None, align: int = 4) -> int:
        self.data += b"\0" * ((-len(self.data)) % align)
        v = {"buffer": 0, "byteOffset": len(self.data), "byteLength": len(raw)}
        if stride:
            v["byteStride"] = stride
        self.data += raw
        self.views.append(v)
        return len(self.views) - 1

    def accessor(self, arr, component: int, type_: str, **kw) -> int:
        dt = {5120: "<i1", 5121: "<u1", 5122: "<i2", 5123: "<u2", 5125: "<u4", 5126: "<f4"}[component]
        a = np.asarray(arr, dtype=dt)
        acc = {"bufferView": self.view(a.tobytes()), "componentType": component, "count": int(a.shape[0]),
               "type": type_}
        acc.update(kw)
        self.accessors.append(acc)
        return len(self.accessors) - 1

    def doc(self, **extra) -> dict:
        d = {"asset": {"version": "2.0"}}
        if self.data:
            uri = "data:application/octet-stream;base64," + base64.b64encode(self.data).decode()
            d["buffers"] = [{"byteLength": len(self.data), "uri": uri}]
            d["bufferViews"] = self.views
        if self.accessors:
            d["accessors"] = self.accessors
        d.update(extra)
        return d


def write(tmp_path, doc: dict, name: str = "t.gltf"):
    p = tmp_path / name
    p.write_text(json.dumps(doc))
    return p


def reader(tmp_path, doc):
    return AccessorReader(read_document(write(tmp_path, doc)))


def refused(path, where: str, *words: str, **kw) -> AssetError:
    with pytest.raises(AssetError) as info:
        load_gltf(path, **kw)
    e = info.value
    assert e.file == str(path) and e.where == where, (e.where, e.problem)
    for w in words:
        assert w in e.problem, e.problem
    return e


# -- accessors -----------------------------------------------------------------------

def test_interleaved_strided_vec3(tmp_path):
    a = np.arange(12, dtype=np.float32).reshape(4, 3)
    b = -a
    raw = np.concatenate((a, b), axis=1).astype("<f4").tobytes()  # 24-byte stride
    blob = Blob()
    v = blob.view(raw, stride=24)
    blob.accessors = [{"bufferView": v, "componentType": 5126, "count": 4, "type": "VEC3"},
                      {"bufferView": v, "byteOffset": 12, "componentType": 5126, "count": 4, "type": "VEC3"}]
    r = reader(tmp_path, blob.doc())
    np.testing.assert_array_equal(r.read(0), a)
    np.testing.assert_array_equal(r.read(1), b)


@pytest.mark.parametrize("ct,raw,want", [
    (5121, [0, 255, 128, 51], [0.0, 1.0, 128 / 255, 0.2]),
    (5120, [-128, -127, 127, 0], [-1.0, -1.0, 1.0, 0.0]),
    (5123, [0, 65535, 32768, 13107], [0.0, 1.0, 32768 / 65535, 0.2]),
    (5122, [-32768, -32767, 32767, 16384], [-1.0, -1.0, 1.0, 16384 / 32767]),
])
def test_normalized_integers(tmp_path, ct, raw, want):
    blob = Blob()
    blob.accessor(raw, ct, "SCALAR", normalized=True)
    r = reader(tmp_path, blob.doc())
    got = r.read(0)
    assert got.dtype == np.float32
    np.testing.assert_allclose(got[:, 0], want, rtol=1e-6)
    assert r.read(0, normalize=False).dtype.kind in "iu"


def test_sparse_over_a_view_and_over_zeros(tmp_path):
    blob = Blob()
    base = blob.accessor(np.ones((5, 2)), 5126, "VEC2")
    iv = blob.view(np.array([1, 4], "<u2").tobytes())
    vv = blob.view(np.array([[7, 8], [9, 10]], "<f4").tobytes())
    sparse = {"count": 2, "indices": {"bufferView": iv, "componentType": 5123}, "values": {"bufferView": vv}}
    blob.accessors[base]["sparse"] = sparse
    blob.accessors.append({"componentType": 5126, "count": 5, "type": "VEC2", "sparse": sparse})
    r = reader(tmp_path, blob.doc())
    np.testing.assert_array_equal(r.read(0), [[1, 1], [7, 8], [1, 1], [1, 1], [9, 10]])
    np.testing.assert_array_equal(r.read(1), [[0, 0], [7, 8], [0, 0], [0, 0], [9, 10]])


@pytest.mark.parametrize("indices,where,word", [
    ([3, 1], "/accessors/0/sparse/indices", "does not increase"),
    ([1, 9], "/accessors/0/sparse/indices", "out of range"),
])
def test_bad_sparse_indices(tmp_path, indices, where, word):
    blob = Blob()
    iv = blob.view(np.array(indices, "<u1").tobytes())
    vv = blob.view(np.zeros((2, 3), "<f4").tobytes())
    blob.accessors = [{"componentType": 5126, "count": 5, "type": "VEC3",
                       "sparse": {"count": 2, "indices": {"bufferView": iv, "componentType": 5121},
                                  "values": {"bufferView": vv}}}]
    with pytest.raises(AssetError) as info:
        reader(tmp_path, blob.doc()).read(0)
    assert info.value.where == where and word in info.value.problem


def test_matrix_columns_are_padded(tmp_path):
    # MAT2 of unsigned bytes: each 2-byte column padded to 4 bytes; data is column-major
    raw = bytes([1, 2, 0, 0, 3, 4, 0, 0, 5, 6, 0, 0, 7, 8])
    blob = Blob()
    v = blob.view(raw)
    blob.accessors = [{"bufferView": v, "componentType": 5121, "count": 2, "type": "MAT2"}]
    got = reader(tmp_path, blob.doc()).read(0)
    np.testing.assert_array_equal(got, [[[1, 3], [2, 4]], [[5, 7], [6, 8]]])


def test_misaligned_float_accessor(tmp_path):
    blob = Blob()
    v = blob.view(np.zeros(8, "<f4").tobytes())
    blob.accessors = [{"bufferView": v, "byteOffset": 2, "componentType": 5126, "count": 2, "type": "SCALAR"}]
    p = write(tmp_path, blob.doc())
    refused(p, "/accessors/0/byteOffset", "not a multiple of the component size 4")


def test_accessor_past_its_view(tmp_path):
    blob = Blob()
    blob.accessor(np.zeros((2, 3)), 5126, "VEC3")
    blob.accessors[0]["count"] = 3
    refused(write(tmp_path, blob.doc()), "/accessors/0", "need 36 bytes", "has 24")


def test_stride_smaller_than_element(tmp_path):
    blob = Blob()
    v = blob.view(np.zeros(12, "<f4").tobytes(), stride=8)
    blob.accessors = [{"bufferView": v, "componentType": 5126, "count": 2, "type": "VEC3"}]
    refused(write(tmp_path, blob.doc()), "/bufferViews/0/byteStride", "smaller than one element")


def test_nan_in_float_data_is_refused(tmp_path):
    blob = Blob()
    blob.accessor([[0, 1, 2], [np.nan, 0, 0]], 5126, "VEC3")
    refused(write(tmp_path, blob.doc()), "/accessors/0", "element 1 is not a finite number")


def test_normalized_float_is_refused(tmp_path):
    blob = Blob()
    blob.accessor([1.0], 5126, "SCALAR", normalized=True)
    refused(write(tmp_path, blob.doc()), "/accessors/0/normalized", "only 8- and 16-bit")


def test_huge_count_without_data_is_refused_fast(tmp_path):
    doc = {"asset": {"version": "2.0"},
           "accessors": [{"componentType": 5126, "count": 10**12, "type": "MAT4"}]}
    refused(write(tmp_path, doc), "/accessors/0/count", "exceed")


# -- container, JSON, URIs ------------------------------------------------------------

def _glb(json_bytes: bytes, bin_bytes: bytes | None = None, *, version=2, length=None) -> bytes:
    json_bytes += b" " * ((-len(json_bytes)) % 4)
    body = struct.pack("<II", len(json_bytes), 0x4E4F534A) + json_bytes
    if bin_bytes is not None:
        bin_bytes += b"\0" * ((-len(bin_bytes)) % 4)
        body += struct.pack("<II", len(bin_bytes), 0x004E4942) + bin_bytes
    total = 12 + len(body) if length is None else length
    return b"glTF" + struct.pack("<II", version, total) + body


@pytest.mark.parametrize("data,where,word", [
    (b"glTF\x02\x00", "byte 6", "12 bytes"),
    (_glb(b'{"asset":{"version":"2.0"}}', version=1), "byte 4", "GLB version 1"),
    (_glb(b'{"asset":{"version":"2.0"}}', length=999), "byte 8", "says 999 bytes"),
    (_glb(b'{"asset":{"version":"2.0"}}')[:-4], "byte 8", "says"),
    (b"glTF" + struct.pack("<II", 2, 28) + struct.pack("<II", 8, 0x004E4942) + b"\0" * 8, "byte 16",
     "first GLB chunk must be JSON"),
    (_glb(b'{"asset":{"version":"1.0"}}'), "/asset/version", "only 2.x"),
])
def test_glb_container_errors(tmp_path, data, where, word):
    p = tmp_path / "t.glb"
    p.write_bytes(data)
    refused(p, where, word)


def test_glb_with_bin_chunk_loads(tmp_path):
    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], "<f4")
    doc = {"asset": {"version": "2.0"}, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
           "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
           "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                          "min": [0, 0, 0], "max": [1, 1, 0]}],
           "bufferViews": [{"buffer": 0, "byteLength": 36}], "buffers": [{"byteLength": 36}]}
    p = tmp_path / "t.glb"
    p.write_bytes(_glb(json.dumps(doc).encode(), pos.tobytes()))
    m = load_gltf(p)
    np.testing.assert_array_equal(m.primitives[0].positions, pos)
    np.testing.assert_array_equal(m.primitives[0].indices, [0, 1, 2])


@pytest.mark.parametrize("text,word", [
    (b'{"asset": {"version": "2.0"}, "nodes": [{"translation": [NaN, 0, 0]}]}', "NaN"),
    (b'{"asset": {"version": "2.0"}, "nodes": [{"translation": [1e999, 0, 0]}]}', "range"),
    (b"\xef\xbb\xbf{}", "byte order mark"),
    (b'{"asset": {"version": "2.0"}', "invalid JSON"),
    (b"[1, 2]", "root must be an object"),
    (b'{"asset": {"version": "2.0"}, "x": ' + b"[" * 5000 + b"]" * 5000 + b"}", "JSON"),
])
def test_bad_json(tmp_path, text, word):
    p = tmp_path / "t.gltf"
    p.write_bytes(text)
    with pytest.raises(AssetError) as info:
        load_gltf(p)
    assert word in info.value.problem and info.value.file == str(p)


@pytest.mark.parametrize("uri,where,word", [
    ("http://example.com/a.bin", "/buffers/0/uri", "not relative"),
    ("file:///etc/passwd", "/buffers/0/uri", "not relative"),
    ("/etc/passwd", "/buffers/0/uri", "not relative"),
    ("missing.bin", "/buffers/0/uri", "cannot read"),
    ("sub", "/buffers/0/uri", "not a regular file"),
    ("../../../../../../../../dev/zero", "/buffers/0/uri", "not a regular file"),
    ("data:text/plain;base64,AAAA", "/buffers/0/uri", "MIME type"),
    ("data:application/octet-stream;base64,@@@@", "/buffers/0/uri", "base64"),
    ("small.bin", "/buffers/0/byteLength", "declares 1000000000000 bytes"),
])
def test_buffer_uris(tmp_path, uri, where, word):
    (tmp_path / "sub").mkdir()
    (tmp_path / "small.bin").write_bytes(b"\0" * 16)
    length = 10**12 if uri == "small.bin" else 12
    doc = {"asset": {"version": "2.0"}, "buffers": [{"byteLength": length, "uri": uri}],
           "bufferViews": [{"buffer": 0, "byteLength": 12}],
           "accessors": [{"bufferView": 0, "componentType": 5126, "count": 1, "type": "VEC3"}],
           "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
           "nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}]}
    refused(write(tmp_path, doc), where, word)


def test_unused_non_relative_buffer_is_not_fetched(tmp_path):
    doc = {"asset": {"version": "2.0"}, "buffers": [{"byteLength": 4, "uri": "https://example.com/a.bin"}]}
    m = load_gltf(write(tmp_path, doc))
    assert any("not fetched" in w for w in m.warnings)


def test_relative_buffer_file_and_percent_encoding(tmp_path):
    (tmp_path / "my data.bin").write_bytes(np.array([1.5, 2.5], "<f4").tobytes())
    doc = {"asset": {"version": "2.0"}, "buffers": [{"byteLength": 8, "uri": "my%20data.bin"}],
           "bufferViews": [{"buffer": 0, "byteLength": 8}],
           "accessors": [{"bufferView": 0, "componentType": 5126, "count": 2, "type": "SCALAR"}]}
    np.testing.assert_array_equal(reader(tmp_path, doc).read(0)[:, 0], [1.5, 2.5])


def test_required_extension_is_named(tmp_path):
    doc = {"asset": {"version": "2.0"}, "extensionsUsed": ["KHR_draco_mesh_compression"],
           "extensionsRequired": ["KHR_draco_mesh_compression"]}
    p = write(tmp_path, doc)
    refused(p, "/extensionsRequired/0", "KHR_draco_mesh_compression")
    assert load_gltf(p, skip_meshes=True).primitives == ()


# -- nodes -----------------------------------------------------------------------------

@pytest.mark.parametrize("nodes,scene,where,word", [
    ([{"children": [1]}, {"children": [0]}], None, "/nodes/", "node loop"),
    ([{"children": [0]}], None, "/nodes/0/children/0", "its own child"),
    ([{"children": [2]}, {"children": [2]}, {}], None, "/nodes/1/children/0", "only one parent"),
    ([{"children": [1]}, {}], [1], "/scenes/0/nodes/0", "not a root"),
    ([{"matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1], "translation": [0, 0, 0]}], None,
     "/nodes/0", "both 'matrix'"),
    ([{"matrix": [1, 0, 0, 0, 1, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]}], None, "/nodes/0/matrix", "shear"),
    ([{"children": [7]}], None, "/nodes/0/children/0", "does not exist"),
])
def test_node_graph_errors(tmp_path, nodes, scene, where, word):
    doc = {"asset": {"version": "2.0"}, "nodes": nodes}
    if scene is not None:
        doc["scenes"] = [{"nodes": scene}]
    with pytest.raises(AssetError) as info:
        load_gltf(write(tmp_path, doc))
    assert info.value.where.startswith(where) and word in info.value.problem, info.value


def test_node_matrix_is_decomposed(tmp_path):
    # translate (1, 2, 3), rotate 90 degrees about Z, scale (2, 2, 2); column-major
    m = np.array([[0, -2, 0, 1], [2, 0, 0, 2], [0, 0, 2, 3], [0, 0, 0, 1]], float)
    doc = {"asset": {"version": "2.0"}, "scenes": [{"nodes": [0]}],
           "nodes": [{"matrix": m.T.reshape(-1).tolist(), "children": [1]}, {"rotation": [0, 0, 0, 0.5]}]}
    model = load_gltf(write(tmp_path, doc))
    sk = model.skeleton
    np.testing.assert_allclose(sk.rest_translations[0], [1, 2, 3])
    np.testing.assert_allclose(sk.rest_scales[0], [2, 2, 2])
    np.testing.assert_allclose(np.abs(sk.rest_rotations[0]), [0, 0, np.sqrt(0.5), np.sqrt(0.5)], atol=1e-12)
    np.testing.assert_allclose(sk.rest_rotations[1], [0, 0, 0, 1])
    assert any("normalised" in w for w in model.warnings)


# -- skin influences -------------------------------------------------------------------

def _skinned_doc(joints0, weights0, joints1=None, weights1=None, *, n_joints=6, wtype=5126):
    blob = Blob()
    V = len(joints0)
    pos = blob.accessor(np.arange(V * 3).reshape(V, 3) * 0.1, 5126, "VEC3",
                        min=[0, 0.1, 0.2], max=[(V - 1) * 0.3, (V - 1) * 0.3 + 0.1, (V - 1) * 0.3 + 0.2])
    attrs = {"POSITION": pos, "JOINTS_0": blob.accessor(joints0, 5121, "VEC4"),
             "WEIGHTS_0": blob.accessor(weights0, wtype, "VEC4", normalized=wtype != 5126)}
    if joints1 is not None:
        attrs["JOINTS_1"] = blob.accessor(joints1, 5121, "VEC4")
        attrs["WEIGHTS_1"] = blob.accessor(weights1, 5126, "VEC4")
    nodes = [{"name": "mesh", "mesh": 0, "skin": 0},
             {"name": "root", "children": list(range(2, n_joints + 1))}]
    nodes += [{"name": f"j{k}", "translation": [k, 0, 0]} for k in range(1, n_joints)]
    return blob.doc(scenes=[{"nodes": [0, 1]}], nodes=nodes, skins=[{"joints": list(range(1, n_joints + 1))}],
                    meshes=[{"primitives": [{"attributes": attrs}]}])


def test_eight_influences_fold_to_the_four_largest(tmp_path):
    j0 = [[0, 1, 2, 3]]
    w0 = [[0.05, 0.3, 0.1, 0.05]]
    j1 = [[4, 5, 1, 0]]
    w1 = [[0.2, 0.02, 0.08, 0.2]]  # joint 1 twice (0.3 + 0.08), joint 0 twice (0.05 + 0.2)
    m = load_gltf(write(tmp_path, _skinned_doc(j0, w0, j1, w1)))
    p = m.primitives[0]
    order = np.argsort(-p.weights[0])
    got = dict(zip(p.joints[0][order].tolist(), p.weights[0][order].tolist()))
    kept = {1: 0.38, 0: 0.25, 4: 0.2, 2: 0.1}
    total = sum(kept.values())
    assert set(got) == set(kept)
    for j, w in kept.items():
        assert got[j] == pytest.approx(w / total, rel=1e-6)
    assert any("twice" in w for w in m.warnings) and any("more than 4" in w for w in m.warnings)


def test_weights_renormalised_and_unweighted_vertices_follow_a_joint(tmp_path):
    j = [[0, 1, 0, 0], [2, 3, 0, 0], [0, 0, 0, 0]]
    w = [[100, 100, 0, 0], [255, 0, 0, 0], [0, 0, 0, 0]]  # normalized ubyte; last row sums to 0
    m = load_gltf(write(tmp_path, _skinned_doc(j, w, wtype=5121)))
    p = m.primitives[0]
    np.testing.assert_allclose(p.weights.sum(axis=1), 1.0, atol=1e-6)
    np.testing.assert_allclose(p.weights[0, :2], [0.5, 0.5], atol=1e-6)
    assert p.joints[1, 1] == 0, "a joint with zero weight is set to 0"
    # no joint above the mesh node, no skin.skeleton: the top-most joint (j0, the root) takes it
    assert p.joints[2, 0] == 0 and p.weights[2, 0] == 1.0
    assert any("no weight" in x for x in m.warnings)


def test_joint_outside_the_skin_is_refused(tmp_path):
    doc = _skinned_doc([[0, 9, 0, 0]], [[0.5, 0.5, 0, 0]])
    refused(write(tmp_path, doc), "/meshes/0/primitives/0/attributes/JOINTS_0", "joint 9", "6 joints")
