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
