"""The four characters: the player's cowboy and three townsfolk, as parameters of the one
generator (proportions, outfit, gait)."""

from __future__ import annotations

from .look import CharacterSpec, Gait, Hat, Outfit, Palette, hex_rgb
from .rig import Proportions

COWBOY = CharacterSpec(
    name="cowboy",
    title="The sheriff (player)",
    proportions=Proportions(),
    outfit=Outfit(
        palette=Palette(),
        hat=Hat(kind="cowboy"),
        vest=True,
        star=True,
        neckerchief=True,
        moustache=True,
        revolvers=True,
        spurs=True,
    ),
    gait=Gait(walk_speed=1.4, walk_fps=66.0, run_speed=3.5, run_cycle=0.70, back_speed=1.0, back_cycle=1.0,
             strafe_speed=0.85, strafe_cycle=0.76, guns=True),
)

TOWNSWOMAN = CharacterSpec(
    name="townswoman",
    title="Townswoman",
    proportions=Proportions(
        height=1.66,
        hip_half_width=0.088,
        shoulder_half_width=0.160,
        upper_arm=0.262,
        lower_arm=0.232,
        hand=0.078,
        finger=0.076,
        foot_back=0.055,
        foot_ball=0.120,
        foot_tip=0.190,
        foot_half_width=0.040,
        waist=(0.128, 0.092),
        pelvis=(0.175, 0.118),
        chest_size=(0.158, 0.112),
        shoulders=(0.168, 0.090),
        neck_radius=0.046,
        head_size=(0.072, 0.110, 0.092),
        thigh=0.078,
        knee_r=0.050,
        calf=0.050,
        ankle_r=0.034,
        upper_arm_r=0.040,
        elbow_r=0.034,
        forearm_r=0.034,
        wrist_r=0.026,
    ),
    outfit=Outfit(
        palette=Palette(
            skin=hex_rgb("#e6b896"),
            hair=hex_rgb("#7a3d1c"),
            shirt=hex_rgb("#e9dfc8"),
            boots=hex_rgb("#3a2a22"),
            sole=hex_rgb("#1c130e"),
            belt=hex_rgb("#5a4f86"),
            buckle=hex_rgb("#5a4f86"),
            skirt=hex_rgb("#4c6a8c"),
            apron=hex_rgb("#efe9da"),
            lips=hex_rgb("#b4544c"),
            neckerchief=hex_rgb("#8c3b4a"),
        ),
        hat=Hat(kind="bonnet", color=hex_rgb("#d9c9a3"), band=hex_rgb("#8c3b4a")),
        vest=False,
        skirt=True,
        apron=True,
        neckerchief=False,
        hair_bun=True,
        boot_top=0.125,
    ),
    gait=Gait(walk_speed=1.4, walk_fps=70.0, run_speed=2.6, run_cycle=0.64, back_speed=1.0, back_cycle=1.05,
              strafe_speed=0.8, strafe_cycle=0.74, step_width=0.15, toe_out_deg=5.0, bob=0.017,
              arm_swing=0.85, lean_deg=1.5),
)

OLDMAN = CharacterSpec(
    name="oldman",
    title="Old man",
    proportions=Proportions(
        height=1.68,
        shoulder_half_width=0.168,
        upper_arm=0.272,
        lower_arm=0.240,
        hand=0.082,
        finger=0.080,
        waist=(0.152, 0.118),
        pelvis=(0.160, 0.112),
        chest_size=(0.162, 0.118),
        shoulders=(0.172, 0.100),
        neck_radius=0.050,
        head_size=(0.074, 0.114, 0.095),
        thigh=0.070,
        knee_r=0.052,
        calf=0.048,
        upper_arm_r=0.042,
        elbow_r=0.037,
        forearm_r=0.036,
        wrist_r=0.028,
        belly=0.024,
        stoop_deg=16.0,
        head_forward=0.020,
    ),
    outfit=Outfit(
        palette=Palette(
            skin=hex_rgb("#d4a58a"),
            hair=hex_rgb("#dcdad4"),
            shirt=hex_rgb("#cfd3cf"),
            vest=hex_rgb("#4b5a3c"),
            trousers=hex_rgb("#6a6258"),
            boots=hex_rgb("#2c241e"),
            belt=hex_rgb("#2a2018"),
            buckle=hex_rgb("#9a9a8c"),
        ),
        hat=Hat(kind="flat", color=hex_rgb("#37342f"), band=hex_rgb("#1c1a17"), crown_height=0.075,
                crown_radius=(0.090, 0.106), brim_radius=(0.185, 0.200), brim_curl=0.0, dent=0.0, pinch=0.0,
                tilt_deg=-2.0, seat=0.055),
        vest=True,
        neckerchief=False,
        moustache=True,
        beard=True,
        boot_top=0.14,
    ),
    gait=Gait(walk_speed=0.6, walk_fps=48.0, run_speed=1.5, run_cycle=0.80, back_speed=0.45, back_cycle=1.40,
              strafe_speed=0.45, strafe_cycle=1.10, stiffness=0.55, arm_swing=0.55, lean_deg=6.0,
              step_width=0.20, toe_out_deg=10.0, bob=0.008, crouch=0.022),
)

BANDIT = CharacterSpec(
    name="bandit",
    title="Bandit",
    proportions=Proportions(
        height=1.84,
        shoulder_half_width=0.190,
        upper_arm=0.300,
        lower_arm=0.262,
        waist=(0.152, 0.104),
        chest_size=(0.185, 0.122),
        shoulders=(0.200, 0.104),
        thigh=0.082,
        upper_arm_r=0.052,
        elbow_r=0.042,
        forearm_r=0.043,
    ),
    outfit=Outfit(
        palette=Palette(
            skin=hex_rgb("#b98462"),
            hair=hex_rgb("#1e1714"),
            shirt=hex_rgb("#7a2e26"),
            vest=hex_rgb("#23211f"),
            trousers=hex_rgb("#4a3b2c"),
            boots=hex_rgb("#1d1917"),
            belt=hex_rgb("#1a1410"),
            buckle=hex_rgb("#8c8c8c"),
            neckerchief=hex_rgb("#b5362c"),
        ),
        hat=Hat(kind="cowboy", color=hex_rgb("#1b1a19"), band=hex_rgb("#6a6a6a"), crown_height=0.140,
                crown_radius=(0.094, 0.112), brim_radius=(0.235, 0.250), brim_curl=0.016, dent=0.012, pinch=0.12,
                tilt_deg=-5.0),
        vest=True,
        bandana_mask=True,
        neckerchief=False,
        revolvers=True,
        spurs=True,
    ),
    gait=Gait(walk_speed=2.2, walk_fps=96.0, run_speed=4.0, run_cycle=0.66, back_speed=1.2, back_cycle=0.95,
              strafe_speed=0.95, strafe_cycle=0.74, arm_swing=1.15, lean_deg=5.0, step_width=0.20, bob=0.024,
              crouch=0.030, guns=True),
)

CHARACTERS: dict[str, CharacterSpec] = {c.name: c for c in (COWBOY, TOWNSWOMAN, OLDMAN, BANDIT)}


def spec(name: str) -> CharacterSpec:
    try:
        return CHARACTERS[name]
    except KeyError:
        raise KeyError(f"no character named {name!r} (have {sorted(CHARACTERS)})") from None

