"""``anima bench crowd``: runs, reports its figures, and its CPU-skinning mode is right."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from anima_app.anim.skinning import pose_model, posed_positions
from anima_app.assets.gltf import load_gltf
from anima_app.bench.crowd import CpuSkinnedCrowd, grid_placements, parse_counts
from anima_app.cli import main
from anima_app.errors import AnimaError
from anima_app.render.renderer import Renderer
from anima_app.render.skinned import CharacterRenderer

COWBOY = Path(__file__).resolve().parent.parent / "scenes" / "characters" / "cowboy.glb"


@pytest.mark.parametrize("mode", ["gpu", "cpu", "rigid"])
def test_bench_crowd_reports_frame_split(mode, capsys):
    assert main(["bench", "crowd", "--character", str(COWBOY), "--clip", "Walk", "--n", "1,3", "--frames", "2",
                 "--warmup", "1", "--size", "96x64", "--mode", mode, "--json"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    fig = json.loads(out[-1])
    assert fig["mode"] == mode and fig["triangles"] == 6064
    for n in ("1", "3"):
        f = fig[n]
        assert f["frame_median_ms"] > 0 and f["frame_p95_ms"] >= f["frame_median_ms"] * 0.5
        assert f["update_median_ms"] >= 0 and f["render_median_ms"] > 0 and f["pipelined_mean_ms"] > 0
        assert abs(f["update_median_ms"] + f["render_median_ms"] - f["frame_median_ms"]) < f["frame_median_ms"]


def test_bad_counts_and_files_are_clear_errors(capsys):
    with pytest.raises(AnimaError, match="--n"):
        parse_counts("1,x")
    with pytest.raises(AnimaError, match="--n"):
        parse_counts("0")
    assert main(["bench", "crowd", "--character", "nope.glb", "--n", "1"]) == 2
    assert "character file not found" in capsys.readouterr().err


def test_grid_is_centred_and_spaced():
    m = grid_placements(10, 2.0)
    xz = m[:, [0, 2], 3]
    assert m.shape == (10, 4, 4) and np.allclose(m[:, :3, :3], np.eye(3))
    d = np.linalg.norm(xz[:, None] - xz[None], axis=-1) + np.eye(10) * 99
    assert np.isclose(d.min(), 2.0)
    assert np.all(np.abs(xz.mean(axis=0)) < 2.0)


def test_cpu_skinning_mode_matches_the_reference(gl_ctx):
    model = load_gltf(COWBOY)
    r = Renderer(gl_ctx)
    cr = CharacterRenderer(r)
    gpu = cr.upload(model)
    clip = model.clip("Walk")
    joints = pose_model(model, clip, np.array([0.1, 0.6]))
    worlds = grid_placements(2, 1.5)
    crowd = CpuSkinnedCrowd(r, gpu, 2)
    crowd.update(worlds, joints)
    for i in range(2):
        ref = np.concatenate([posed_positions(model, p, joints[i]) for p in gpu.primitives])
        ref = ref @ worlds[i, :3, :3].T + worlds[i, :3, 3]
        assert np.abs(crowd.out[i, :, :3] - ref).max() < 1e-5
    cr.release()
    r.release()
