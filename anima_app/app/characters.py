"""What the app plays: the game session with its characters, and how they are drawn.

:func:`build_session` makes the :class:`~anima_app.game.session.GameSession` of a scene
with the player's animation (``scenes/characters/cowboy.glb`` played by
``scenes/animators/player.json`` with foot IK from ``scenes/settings/cowboy.footik.json``,
through :class:`~anima_app.game.animation.CharacterAnimation`) when those parts are
available. :class:`CharacterDrawer` turns the session's characters into the renderer's
drawables: skinned meshes (``anima_app.render.skinned``) when available, else a capsule
per character, so the scene is playable with any subset of the parts.
"""

from __future__ import annotations

import importlib

import numpy as np

from ..errors import AnimaError
from ..geometry import flat_shaded

PLAYER_COLOR = (0.75, 0.32, 0.18, 1.0)


def _optional(module: str):
    """A module of this package that may not exist yet (None if absent)."""
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if exc.name == module:
            return None
        raise


def build_animation(scene_def, world, npcs: int = 0):
    """The CharacterAnimation of the player (and ``npcs`` townsfolk), or None if the
    animation module is absent."""
    mod = _optional("anima_app.game.animation")
    if mod is None:
        return None
    factory = getattr(mod, "player_animation", None) or mod.CharacterAnimation.for_player
    return factory(scene_def, world)


def build_session(scene_def, *, npcs: int = 0, on_escape=None, world=None, animate: bool = True):
    """A GameSession of the scene: the player with its animation and ``npcs`` townsfolk."""
    from ..game.session import GameSession
    from ..physics.world import PhysicsWorld

    world = world if world is not None else PhysicsWorld.from_scene(scene_def)
    anim = build_animation(scene_def, world, npcs) if animate else None
    kw = {}
    if npcs:
        import inspect

        if "npcs" not in inspect.signature(GameSession).parameters:
            raise AnimaError(f"--npcs {npcs}: this build has no townsfolk (the NPC module is not there yet)")
        kw["npcs"] = npcs
    return GameSession(scene_def, world=world, on_escape=on_escape, animation=anim, **kw)


def capsule_mesh(radius: float = 0.25, height: float = 1.75, color=PLAYER_COLOR):
    """A standing capsule with its feet at the origin (the stand-in for a character)."""
    import trimesh

    m = trimesh.creation.capsule(height=height - 2 * radius, radius=radius, count=[10, 10])
    v = np.asarray(m.vertices, dtype=np.float64)
    v = v[:, [0, 2, 1]]            # trimesh's capsule runs along Z; stand it up along +Y
    v[:, 1] += height / 2
    f = np.asarray(m.faces)[:, [0, 2, 1]]   # the axis swap mirrored it: keep faces outward
    return flat_shaded("capsule", v, f, color)


class CharacterDrawer:
    """Drawables of the session's characters for one frame."""

    def __init__(self, renderer):
        self.renderer = renderer
        self._skinned = None
        mod = _optional("anima_app.render.skinned")
        self._skinned_mod = mod
        self._capsule = None

    def drawables(self, session, alpha: float) -> list:
        views = session.character_views(alpha)
        if views and self._skinned_mod is not None:
            if self._skinned is None:
                self._skinned = self._skinned_mod.SkinnedCharacters(self.renderer)
            return self._skinned.drawables(views)
        from ..game.camera import FIRST_PERSON
        from ..render.renderer import MeshInstance

        if self._capsule is None:
            self._capsule = self.renderer.upload_mesh(capsule_mesh(), "capsule")
        mats = session.character_matrices(alpha)
        out = []
        for i, m in enumerate(mats):
            if i == session.player.row and session.camera_mode == FIRST_PERSON:
                continue   # the camera is inside the player's head
            out.append(MeshInstance(self._capsule, m))
        return out

    def release(self) -> None:
        if self._capsule is not None:
            self._capsule.release()
        if self._skinned is not None and hasattr(self._skinned, "release"):
            self._skinned.release()
