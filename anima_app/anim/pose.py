"""Poses as struct-of-arrays, and the batched local->model job.

A ``Pose`` holds local (parent-relative) translations (..., J, 3), rotations (..., J, 4)
xyzw and scales (..., J, 3). Leading axes are characters (or times): every function here
works on any number of them at once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..mathx import transform
from .skeleton import Skeleton


@dataclass(eq=False)
class Pose:
    translations: np.ndarray  # (..., J, 3)
    rotations: np.ndarray  # (..., J, 4)
    scales: np.ndarray  # (..., J, 3)

    @staticmethod
    def rest(skeleton: Skeleton, batch: tuple[int, ...] = ()) -> Pose:
        J = skeleton.num_joints
        return Pose(
            np.broadcast_to(skeleton.rest_translations, batch + (J, 3)).copy(),
            np.broadcast_to(skeleton.rest_rotations, batch + (J, 4)).copy(),
            np.broadcast_to(skeleton.rest_scales, batch + (J, 3)).copy(),
        )

    def copy(self) -> Pose:
        return Pose(self.translations.copy(), self.rotations.copy(), self.scales.copy())

    @property
    def batch_shape(self) -> tuple[int, ...]:
        return self.rotations.shape[:-2]

    def local_matrices(self, out: np.ndarray | None = None) -> np.ndarray:
        return transform.compose_trs(self.translations, self.rotations, self.scales, out=out)


def local_to_model(
    skeleton: Skeleton, local: np.ndarray, out: np.ndarray | None = None, root: np.ndarray | None = None
) -> np.ndarray:
    """Model-space matrices (..., J, 4, 4) from local matrices (..., J, 4, 4).

    One batched matmul per hierarchy level (parents come before children). ``root``
    (..., 4, 4), if given, is applied to the roots (for example the character's placement
    in the world), so the result is then in world space.
    """
    if out is None:
        out = np.empty_like(local)
    lv0 = skeleton.levels[0] if skeleton.levels else np.zeros(0, dtype=np.intp)
    if root is None:
        out[..., lv0, :, :] = local[..., lv0, :, :]
    else:
        out[..., lv0, :, :] = np.asarray(root)[..., None, :, :] @ local[..., lv0, :, :]
    parents = skeleton.parents
    for lv in skeleton.levels[1:]:
        out[..., lv, :, :] = out[..., parents[lv], :, :] @ local[..., lv, :, :]
    return out
