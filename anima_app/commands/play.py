"""``anima``: play the test scene in a GLFW window (being built: see issue 2)."""

from __future__ import annotations

import argparse

from ..errors import AnimaError


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scene", default="scenes/test_scene.json", help="scene file")
    parser.add_argument("--frames", type=int, default=0, help="quit after N frames (0: run until closed)")
    parser.add_argument("--screenshot", default=None, help="save the last frame to this PNG")


def run(args: argparse.Namespace) -> int:
    raise AnimaError("the window is not built yet")
