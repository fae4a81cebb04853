"""``anima bench``: out-of-range options are clear errors before any work, never tracebacks."""

from __future__ import annotations

import pytest

from anima_app.cli import main


@pytest.mark.parametrize(
    "argv, message",
    [
        (["animator", "--frames", "0"], "--frames and --repeats must be >= 1"),
        (["animator", "--repeats", "-1"], "--frames and --repeats must be >= 1"),
        (["animator", "--n", "1,x"], "--n: expected comma-separated whole numbers"),
        (["animator", "--n", "0"], "--n: 1..100000 characters"),
        (["footik", "--max-seconds", "-1"], "--max-seconds must be a number of seconds > 0"),
        (["footik", "--max-seconds", "nan"], "--max-seconds must be a number of seconds > 0"),
        (["footik", "--batch", "-3"], "--batch: characters in the batched timing, >= 0"),
        (["casts", "--points", "0"], "--points must be >= 4"),
        (["crowd", "--frames", "0"], "--frames must be >= 1"),
        (["frame", "--frames", "0"], "--frames must be >= 1"),
        (["render", "--frames", "0"], "--frames must be >= 1"),
        (["gltf-load", "--repeats", "0"], "--repeats must be at least 1"),
    ],
)
def test_bad_bench_options_are_clear_errors(argv, message, capsys):
    assert main(["bench", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err, err
