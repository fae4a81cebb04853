"""The humanoid bone layout: Unity's humanoid bone names, and named bone groups for masks.

The player's skeleton has 49 bones: Unity's 55 humanoid bones (HumanBodyBones) with four
fingers per hand instead of five (the Ring finger is left out). That gives 7 unpaired
bones (Hips, Spine, Chest, UpperChest, Neck, Head, Jaw) and 21 per side: 4 in the leg
(UpperLeg, LowerLeg, Foot, Toes) and 17 that the thesis counts with the arm and hand
(Shoulder, UpperArm, LowerArm, Hand, 4 fingers x 3, and the Eye).

``HUMANOID_BONES`` lists (name, parent name) parent-before-child; ``GROUPS`` names the
bone sets an avatar mask may use.
"""

from __future__ import annotations

FINGERS = ("Thumb", "Index", "Middle", "Little")
PHALANGES = ("Proximal", "Intermediate", "Distal")
SIDES = ("Left", "Right")


def _bones() -> list[tuple[str, str | None]]:
    out: list[tuple[str, str | None]] = [
        ("Hips", None),
        ("Spine", "Hips"),
        ("Chest", "Spine"),
        ("UpperChest", "Chest"),
        ("Neck", "UpperChest"),
        ("Head", "Neck"),
        ("Jaw", "Head"),
    ]
    for s in SIDES:
        out += [(f"{s}Eye", "Head")]
    for s in SIDES:
        out += [
            (f"{s}UpperLeg", "Hips"),
            (f"{s}LowerLeg", f"{s}UpperLeg"),
            (f"{s}Foot", f"{s}LowerLeg"),
            (f"{s}Toes", f"{s}Foot"),
        ]
    for s in SIDES:
        out += [
            (f"{s}Shoulder", "UpperChest"),
            (f"{s}UpperArm", f"{s}Shoulder"),
            (f"{s}LowerArm", f"{s}UpperArm"),
            (f"{s}Hand", f"{s}LowerArm"),
        ]
        for f in FINGERS:
            parent = f"{s}Hand"
            for p in PHALANGES:
                out.append((f"{s}{f}{p}", parent))
                parent = f"{s}{f}{p}"
    return out


HUMANOID_BONES: tuple[tuple[str, str | None], ...] = tuple(_bones())
BONE_NAMES: tuple[str, ...] = tuple(n for n, _ in HUMANOID_BONES)
assert len(BONE_NAMES) == 49


def _side_group(s: str) -> dict[str, tuple[str, ...]]:
    fingers = tuple(f"{s}{f}{p}" for f in FINGERS for p in PHALANGES)
    return {
        f"{s}Leg": (f"{s}UpperLeg", f"{s}LowerLeg", f"{s}Foot", f"{s}Toes"),
        f"{s}Fingers": fingers,
        f"{s}Arm": (f"{s}Shoulder", f"{s}UpperArm", f"{s}LowerArm", f"{s}Hand") + fingers,
    }


GROUPS: dict[str, tuple[str, ...]] = {
    "Body": ("Hips", "Spine", "Chest", "UpperChest"),
    "Head": ("Neck", "Head", "Jaw", "LeftEye", "RightEye"),
    **_side_group("Left"),
    **_side_group("Right"),
}
GROUPS["UpperBody"] = (
    ("Spine", "Chest", "UpperChest") + GROUPS["Head"] + GROUPS["LeftArm"] + GROUPS["RightArm"]
)
GROUPS["LowerBody"] = ("Hips",) + GROUPS["LeftLeg"] + GROUPS["RightLeg"]
