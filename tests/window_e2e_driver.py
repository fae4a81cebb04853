"""Drives the real ``anima`` window with xdotool (run under ``xvfb-run``); used by
tests/test_window_e2e.py.

    xvfb-run -a python tests/window_e2e_driver.py OUT_DIR

It starts ``python -m anima_app`` on the display, finds its window by name, focuses it,
and then for each step sends real key / mouse events and presses F12, waiting (with a
timeout) for the app to report the screenshot it saved. It prints one JSON object: the
steps, each with its screenshot path and the app's description of what it showed, and the
app's exit status.
"""

from __future__ import annotations

import json
import os
import queue
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TITLE = "7S-Anima"
SIZE = os.environ.get("ANIMA_E2E_SIZE", "640x360")
NPCS = os.environ.get("ANIMA_E2E_NPCS", "3")   # the three platform walkers: llvmpipe frames stay short


def xdo(*args, timeout=20.0) -> str:
    r = subprocess.run(["xdotool", *args], capture_output=True, text=True, timeout=timeout)
    if r.returncode != 0:
        raise RuntimeError(f"xdotool {' '.join(args)} failed: {r.stderr.strip()}")
    return r.stdout.strip()


def _player(state: str):
    for part in state.split(", "):
        if part.startswith("player "):
            return [float(v) for v in part[len("player "):].split(",")]
    return None


def _dist(a, b) -> float:
    return ((a[0] - b[0]) ** 2 + (a[2] - b[2]) ** 2) ** 0.5 if a and b else 0.0


def _png_size(path: str) -> tuple[int, int]:
    from PIL import Image

    with Image.open(path) as im:
        return im.size


def main(out_dir: str) -> int:
    out = Path(out_dir)
    shots_dir = out / "screenshots"
    proc = subprocess.Popen(
        [sys.executable, "-m", "anima_app", "--size", SIZE, "--samples", "0", "--npcs", NPCS,
         "--screenshot-dir", str(shots_dir)],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, bufsize=1)
    lines: queue.Queue[str] = queue.Queue()

    def reader():
        for line in proc.stdout:
            lines.put(line.rstrip("\n"))

    threading.Thread(target=reader, daemon=True).start()
    result: dict = {"steps": [], "error": None}
    t_start = time.monotonic()
    try:
        wid = None
        deadline = time.monotonic() + 60
        while wid is None and time.monotonic() < deadline:
            if proc.poll() is not None:
                raise RuntimeError(f"anima exited early ({proc.returncode}): {proc.stderr.read()}")
            r = subprocess.run(["xdotool", "search", "--onlyvisible", "--name", f"^{TITLE}$"], capture_output=True,
                               text=True)
            ids = r.stdout.split()
            if ids:
                wid = ids[-1]
            else:
                time.sleep(0.1)
        if wid is None:
            raise RuntimeError("the anima window did not appear within 60 s")
        for _ in range(100):   # the window may not be viewable yet right after mapping
            try:
                xdo("windowfocus", "--sync", wid, timeout=5)
                break
            except (RuntimeError, subprocess.TimeoutExpired):
                time.sleep(0.1)
        else:
            raise RuntimeError("cannot focus the anima window")
        geo = xdo("getwindowgeometry", wid)
        result["window"] = {"id": wid, "geometry": geo}

        def shot(name: str, timeout: float = 60.0) -> dict:
            xdo("key", "F12")
            deadline = time.monotonic() + timeout
            while time.monotonic() < deadline:
                try:
                    line = lines.get(timeout=0.2)
                except queue.Empty:
                    if proc.poll() is not None:
                        raise RuntimeError(f"anima exited ({proc.returncode}) while waiting for {name}") from None
                    continue
                if line.startswith("screenshot: "):
                    rest = line[len("screenshot: "):]
                    path, _, desc = rest.partition(" [")
                    step = {"name": name, "path": path, "state": desc.rstrip("]"),
                            "t": round(time.monotonic() - t_start, 2)}
                    result["steps"].append(step)
                    return step
            raise RuntimeError(f"no screenshot for step {name!r} within {timeout} s")

        def key(name: str, step: str | None = None) -> dict:
            """One key press, then a screenshot: the app has handled the key once it reports
            the screenshot (events that arrive between two frames share one simulation step,
            so keys are never sent faster than the app takes them)."""
            xdo("key", name)
            return shot(step or f"after {name}")

        shot("menu")
        key("Down")
        key("Return", "controls")
        key("Escape", "back_to_menu")
        key("Up")
        st = key("Return", "start")
        for _ in range(20):           # the first Start shows "Loading..." while the scene is built
            if st["state"].startswith("scene"):
                break
            st = shot("start")
        start = _player(result["steps"][-1]["state"])
        xdo("keydown", "w")          # hold W until the player has walked 0.6 m (slow frames
        for _ in range(20):          # simulate less than the wall time: the loop caps a frame)
            time.sleep(0.3)
            st = shot("walk")
            if start is not None and _dist(_player(st["state"]), start) >= 0.6:
                break
        xdo("keyup", "w")
        shot("stopped")
        key("F1", "first_person")
        key("F1", "foot_view")
        key("F1", "third_person")
        for k in range(6):            # turn the camera about 180 degrees (0.15 deg/px): the platforms
            xdo("mousemove_relative", "--", "200", "0")
            if k % 2:
                shot(f"turning {k}")  # GLFW re-centres the hidden cursor between frames
        shot("townsfolk")
        xdo("mousedown", "3")
        time.sleep(0.8)
        shot("aim")
        xdo("mouseup", "3")
        shot("aim_released")
        key("Tab", "inspector")
        key("Tab", "inspector_closed")
        xdo("key", "F11")             # fullscreen: the window takes the screen's size
        result["fullscreen_sizes"] = sizes = []
        for k in range(8):
            st = shot(f"fullscreen {k}")
            sizes.append(_png_size(st["path"]))
            if sizes[-1] != tuple(int(v) for v in SIZE.split("x")):
                break
            time.sleep(0.25)
        xdo("key", "F11")             # and back
        result["windowed_sizes"] = sizes = []
        for k in range(8):
            st = shot(f"windowed {k}")
            sizes.append(_png_size(st["path"]))
            if sizes[-1] == tuple(int(v) for v in SIZE.split("x")):
                break
            time.sleep(0.25)
        key("Escape", "escape_menu")
        key("Down")
        key("Down")
        xdo("key", "Return")          # Quit
        proc.wait(timeout=30)
    except Exception as exc:  # noqa: BLE001 - reported to the test
        result["error"] = f"{type(exc).__name__}: {exc}"
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
        result["returncode"] = proc.returncode
        result["stderr"] = proc.stderr.read()[-4000:] if proc.stderr else ""
        result["seconds"] = round(time.monotonic() - t_start, 2)
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
