"""The animator benchmark runs and reports its figures (timing itself is not asserted)."""

from __future__ import annotations

import json

from anima_app.cli import main


def test_bench_animator_runs(capsys):
    assert (
        main(
            [
                "bench",
                "animator",
                "--n",
                "1,3",
                "--frames",
                "2",
                "--repeats",
                "1",
                "--json",
                "--character",
                "synthetic",
            ]
        )
        == 0
    )
    out = capsys.readouterr().out.strip().splitlines()
    fig = json.loads(out[-1])
    assert set(fig["results"]) == {"1", "3"}
    assert fig["joints"] == 49 and fig["layers"] == 3
    for r in fig["results"].values():
        assert r["us_per_char_median"] > 0 and 2.0 <= r["samples_per_char"] <= 6.0
