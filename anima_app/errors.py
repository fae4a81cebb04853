"""Errors that users see.

Every file the app reads is validated at load. A problem is reported as one of these
errors, naming the file, the place in it (a JSON path or pointer) and what is wrong, so
that a bad file never produces a traceback from deep inside, a NaN pose or a half-load.
"""

from __future__ import annotations

from pathlib import Path


class AnimaError(Exception):
    """Base class of the errors the app reports to its user (the CLI prints them plainly)."""


class FileFormatError(AnimaError):
    """A file the app reads is wrong: ``file``, ``where`` (JSON path or pointer) and ``problem``."""

    def __init__(self, file: str | Path | None, where: str, problem: str):
        self.file = str(file) if file is not None else "<memory>"
        self.where = where or "/"
        self.problem = problem
        super().__init__(f"{self.file}: at {self.where}: {problem}")


class SceneError(FileFormatError):
    """A scene file (scenes/*.json) is wrong."""


class AssetError(FileFormatError):
    """A glTF / GLB asset is wrong or uses something we do not support."""


class AnimatorError(FileFormatError):
    """An animator controller file (scenes/animators/*.json) is wrong."""


class InputScriptError(FileFormatError):
    """An input script (recorded or hand-written) is wrong."""


class SettingsError(FileFormatError):
    """A settings file, or a setting changed at run time, is out of range or wrong."""


class JobError(AnimaError, ValueError):
    """A runtime job (sampling, blending, IK ...) was given invalid inputs."""
