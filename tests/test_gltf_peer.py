"""Our glTF poses against three.js's (GLTFLoader + AnimationMixer + applyBoneTransform).

For every model with a reference pose file (../shared/assets/reference-poses/), at every
reference time of its first clip: joint world matrices, skinning matrices and skinned
vertex positions (vertices 0, 10, 100 of each skinned primitive) must match within 1e-4
relative to the model's size (the bounding-box diagonal) for translations and positions,
and within 1e-4 relative to the matrix's own scale for the 3x3 part. Joints are matched by
glTF node index. Run with ``-s`` to see the max error per model.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from gltf_checks import model_size, shared_assets

from anima_app.anim.skinning import pose_model, posed_positions, skinning_matrices
from anima_app.assets.gltf import load_gltf
from anima_app.errors import AssetError

TOL = 1e-4
ASSETS = shared_assets()


def _cases() -> list:
    if ASSETS is None:
        return [pytest.param(None, id="no-shared-assets")]
    refs = sorted((ASSETS / "reference-poses").glob("*/*.pose.nq.json"))
    return [pytest.param(r, id=r.name.replace(".pose.nq.json", "")) for r in refs]


def _model_file(ref_path: Path, ref: dict) -> Path:
    group = ref_path.parent.name  # "external" or "asset-generator"
    hits = sorted((ASSETS / group).rglob(ref["model"]))
    assert hits, f"{ref['model']} not found under {ASSETS / group}"
    return hits[0]


def _mat(cm) -> np.ndarray:
    return np.asarray(cm, dtype=np.float64).reshape(4, 4).T


def _matrix_error(ours: np.ndarray, theirs: np.ndarray, size: float) -> float:
    lin = np.abs(ours[:3, :3] - theirs[:3, :3]).max() / max(1.0, np.abs(theirs[:3, :3]).max())
    trans = np.abs(ours[:3, 3] - theirs[:3, 3]).max() / size
    return float(max(lin, trans, np.abs(ours[3] - theirs[3]).max()))


@pytest.mark.parametrize("ref_path", _cases())
def test_pose_matches_threejs(ref_path):
    if ref_path is None:
        pytest.skip("third-party assets not found (../shared, $ANIMA_SHARED or /work/shared)")
    ref = json.loads(ref_path.read_text())
    path = _model_file(ref_path, ref)
    draco = "draco" in ref["model"].lower()
    if draco:  # the loader refuses it, naming the extension; its joints are still checked
        with pytest.raises(AssetError) as info:
            load_gltf(path)
        assert info.value.where == "/extensionsRequired/0"
        assert "KHR_draco_mesh_compression" in info.value.problem and info.value.file == str(path)
    model = load_gltf(path, skip_meshes=draco)
    size = model_size(model)
    assert size > 0
    clip = None if ref["clip"] is None else model.clips[ref["clip"]["index"]]
    if clip is not None:
        assert abs(clip.duration - ref["clip"]["duration"]) <= 1e-6 * max(1.0, clip.duration)
    joint_of_node = {int(n): j for j, n in enumerate(model.skeleton.node_index)}
    err = {"world": 0.0, "skinning": 0.0, "vertices": 0.0}
    counts = {"joints": 0, "vertices": 0}
    for pose in ref["poses"]:
        world = pose_model(model, clip, pose["time"])
        for s in pose["skins"]:
            skin = model.skins[s["skin"]]
            assert len(skin.joints) == len(s["joints"])
            smats = skinning_matrices(world, skin)
            for jt in s["joints"]:
                j = joint_of_node[jt["node"]]
                assert skin.joints[jt["joint"]] == j, "skin joint order differs from the file's"
                err["world"] = max(err["world"], _matrix_error(world[j], _mat(jt["world"]), size))
                e = _matrix_error(smats[jt["joint"]], _mat(jt["skinning"]), size)
                err["skinning"] = max(err["skinning"], e)
                counts["joints"] += 1
        for nd in pose.get("nodes", []):
            e = _matrix_error(world[joint_of_node[nd["node"]]], _mat(nd["world"]), size)
            err["world"] = max(err["world"], e)
            counts["joints"] += 1
        for v in pose["vertices"]:
            prim = [p for p in model.primitives
                    if (p.mesh_index, p.primitive_index) == (v["mesh"], v["primitive"])
                    and int(model.skeleton.node_index[p.node]) == v["node"]]
            assert len(prim) == 1, f"primitive {v['mesh']}/{v['primitive']} on node {v['node']} not found"
            p = prim[0]
            assert p.skin == v["skin"]
            np.testing.assert_allclose(p.positions[v["vertex"]], v["bind_position"], atol=1e-6)
            ours = posed_positions(model, p, world)[v["vertex"]]
            err["vertices"] = max(err["vertices"], float(np.abs(ours - v["skinned_world"]).max()) / size)
            counts["vertices"] += 1
    assert counts["joints"] > 0, "the reference file has no joints or nodes to compare"
    print(f"\npeer {ref['model']:<30s} size {size:9.4g}  max rel. error: world {err['world']:.1e}  "
          f"skinning {err['skinning']:.1e}  vertices {err['vertices']:.1e}  "
          f"({counts['joints']} joint poses, {counts['vertices']} vertices)")
    assert max(err.values()) <= TOL, err
