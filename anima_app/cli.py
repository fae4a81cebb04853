"""The ``anima`` command.

``anima`` with no sub-command plays the test scene in a window. The sub-commands live in
their own modules, each with ``configure(parser)`` and ``run(args) -> int``:

    anima shot           headless EGL screenshot (anima_app.commands.shot)
    anima bench NAME     benchmarks (anima_app.bench.<name>)
    anima check-asset    inspect / validate a glTF file (anima_app.commands.check_asset)
    anima build-assets   write the authored characters (anima_app.commands.build_assets)

Errors a user caused (a bad file, a bad option) are printed as one clear line and give
exit status 2; they never show a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from .errors import AnimaError

# sub-command name -> module (each defines configure(parser) and run(args))
COMMANDS: dict[str, tuple[str, str]] = {
    "shot": ("anima_app.commands.shot", "render a screenshot headless through EGL"),
    "bench": ("anima_app.bench", "run a benchmark (anima bench NAME --json)"),
    "check-asset": ("anima_app.commands.check_asset", "inspect and validate a glTF / GLB file"),
    "build-assets": ("anima_app.commands.build_assets", "write the authored characters (GLB)"),
}

PLAY_MODULE = "anima_app.commands.play"


def _module(name: str):
    return importlib.import_module(name)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="anima",
        description="7S-Anima: walk the test scene (no sub-command), or run a tool.",
    )
    _module(PLAY_MODULE).configure(parser)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (modname, helptext) in COMMANDS.items():
        try:
            mod = _module(modname)
        except ModuleNotFoundError as exc:  # a tool whose module is absent is not offered
            if exc.name and exc.name.startswith("anima_app"):
                continue
            raise
        p = sub.add_parser(name, help=helptext, description=(mod.__doc__ or "").strip().split("\n")[0])
        mod.configure(p)
        p.set_defaults(_run=mod.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    run = getattr(args, "_run", None) or _module(PLAY_MODULE).run
    try:
        return int(run(args) or 0)
    except AnimaError as exc:
        print(f"anima: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # output piped into `head` and closed early
        import os

        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
