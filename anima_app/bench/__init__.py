"""``anima bench NAME``: the project's benchmarks.

Each benchmark is a module ``anima_app.bench.<name>`` with ``configure(parser)`` and
``run(args) -> dict``. It prints a human-readable table; with ``--json`` it also prints one
JSON object of its figures on the last line. Figures are medians of repeated runs (these
machines are noisy), with p95 where it matters.
"""

from __future__ import annotations

import argparse
import importlib
import json

# benchmark name -> (module, one-line description)
BENCHES: dict[str, tuple[str, str]] = {
    "render": ("anima_app.bench.render", "static test scene frame time, headless"),
    "casts": ("anima_app.bench.casts", "ray and box casts on the test scene (foot IK queries)"),
    "gltf-load": ("anima_app.bench.gltf_load", "glTF load time per file, and CPU skinning of one pose"),
    "animator": ("anima_app.bench.animator", "animator update: microseconds per character (player.json)"),
    "controller": ("anima_app.bench.controller", "character controller moves on the test scene (us per move)"),
    "frame": ("anima_app.bench.frame", "the whole game loop headless: frame, update and render times"),
    "footik": ("anima_app.bench.footik", "foot-IK grounding per method on the test scene's routes, and its cost"),
    "crowd": ("anima_app.bench.crowd", "N animated glTF characters (instanced GPU skinning), frame time"),
}


def configure(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="bench", metavar="NAME", required=True)
    for name, (modname, helptext) in BENCHES.items():
        try:
            mod = importlib.import_module(modname)
        except ModuleNotFoundError as exc:
            if exc.name and exc.name.startswith("anima_app"):
                continue
            raise
        p = sub.add_parser(name, help=helptext)
        p.add_argument("--json", action="store_true", help="print one JSON object of the figures last")
        mod.configure(p)
        p.set_defaults(_bench=mod.run)


def run(args: argparse.Namespace) -> int:
    figures = args._bench(args)
    if args.json:
        print(json.dumps(figures, sort_keys=True))
    return 0
