"""``anima bench frame`` runs the game loop and reports its figures (timing is not asserted)."""

from __future__ import annotations

import json

from anima_app.cli import main


def test_bench_frame_runs_the_walk_and_splits_update_and_render(capsys):
    assert main(["bench", "frame", "--npcs", "0", "--sizes", "160x90,96x54", "--frames", "4", "--warmup", "2",
                 "--samples", "0", "--json"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    fig = json.loads(out[-1])
    assert [c["size"] for c in fig["cases"]] == ["160x90", "96x54"]
    for c in fig["cases"]:
        assert c["npcs"] == 0 and c["characters"] == 1
        f, u, r = c["frame"], c["update"], c["render"]
        assert 0 < u["median_ms"] < f["median_ms"] and r["median_ms"] > 0
        assert f["p95_ms"] >= f["median_ms"]
        assert c["player_moved_m"] > 0.05, "the scripted walk did not move the player"
    assert "median" in out[1] and "update" in out[1]


def test_bench_frame_without_pipelining_reports_it(capsys):
    assert main(["bench", "frame", "--npcs", "0", "--sizes", "96x54", "--frames", "3", "--warmup", "1",
                 "--samples", "0", "--no-pipeline", "--json"]) == 0
    c = json.loads(capsys.readouterr().out.strip().splitlines()[-1])["cases"][0]
    assert c["pipelined"] is False
    assert 0 < c["update"]["median_ms"] < c["frame"]["median_ms"]


def test_pipelined_loop_draws_the_same_frames(gl):
    """HeadlessGame.frame(present): the present between the step and the render and the
    flush after it change when the driver works, not what is drawn."""
    from anima_app.app.game_app import AppOptions, HeadlessGame
    from anima_app.bench.frame import walk_script
    from anima_app.resources import scene_path
    from anima_app.scene import load_scene

    scene_def = load_scene(scene_path("scenes/test_scene.json"))
    images = []
    for pipelined in (False, True):
        frames = []
        with HeadlessGame((96, 54), walk_script(8), AppOptions(start=True), samples=0, ctx=gl,
                          scene_def=scene_def) as g:
            for _ in range(6):
                g.frame(gl.finish if pipelined else None)
                frames.append(g.rgb())
        images.append(frames)
    for a, b in zip(*images):
        assert a.std() > 5 and (a == b).all()
