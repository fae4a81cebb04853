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


PLAYER_MODEL = "characters/cowboy.glb"
PLAYER_ANIMATOR = "animators/player.json"


def build_animation(world):
    """The player's CharacterAnimation: the cowboy played by player.json, with the foot IK
    of settings/cowboy.footik.json (row 0)."""
    from ..game.animation import CharacterAnimation

    anim = CharacterAnimation(world)
    anim.add(PLAYER_MODEL, PLAYER_ANIMATOR)
    return anim


def build_session(scene_def, *, npcs: int = 0, on_escape=None, world=None, animate: bool = True):
    """A GameSession of the scene: the animated player and ``npcs`` townsfolk
    (``anima_app.game.npc``, where present). ``animate`` False: no animation (a capsule)."""
    import inspect

    from ..game.session import GameSession
    from ..physics.world import PhysicsWorld

    world = world if world is not None else PhysicsWorld.from_scene(scene_def)
    anim = build_animation(world) if animate else None
    kw = {}
    if npcs:
        if _optional("anima_app.game.npc") is None:
            raise AnimaError(f"--npcs {npcs}: this build has no townsfolk (anima_app.game.npc is not there)")
        if "npcs" in inspect.signature(GameSession).parameters:
            kw["npcs"] = int(npcs)     # the session adds their bodies, brains and animation rows
    session = GameSession(scene_def, world=world, on_escape=on_escape, animation=anim, **kw)
    if npcs and not kw:
        from ..game.npc import add_townsfolk

        add_townsfolk(session, int(npcs))
    return session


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
    """Drawables of the session's characters for one frame: the skinned characters
    (``anima_app.render.skinned``), or a capsule per character for a session without
    animation."""

    def __init__(self, renderer):
        self.renderer = renderer
        self._skinned = None
        self._capsule = None

    def drawables(self, session, alpha: float, camera=None, pixel_height: int | None = None) -> list:
        """With the frame's ``camera`` (and the target's ``pixel_height``), characters out of
        view are left out of the lit pass and far ones drawn at a coarser level of detail."""
        views = session.character_views(alpha)
        if views:
            if self._skinned is None:
                from ..render.skinned import CharacterRenderer

                self._skinned = CharacterRenderer(self.renderer)
            return self._skinned.frame(views, camera=camera, pixel_height=pixel_height)
        from ..game.camera import FIRST_PERSON
        from ..render.renderer import MeshInstance

        if self._capsule is None:
            self._capsule = self.renderer.upload_mesh(capsule_mesh(), "capsule")
        out = []
        for i, m in enumerate(session.character_matrices(alpha)):
            if i == session.player.row and session.camera_mode == FIRST_PERSON:
                continue   # the camera is inside the player's head
            out.append(MeshInstance(self._capsule, m))
        return out

    @property
    def skinning_seconds(self) -> float:
        return float(getattr(self._skinned, "last_update_s", 0.0)) if self._skinned is not None else 0.0

    def release(self) -> None:
        if self._capsule is not None:
            self._capsule.release()
        if self._skinned is not None:
            self._skinned.release()
