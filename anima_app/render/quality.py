"""Render quality presets: MSAA samples and renderer settings, by name.

llvmpipe (a CPU rasteriser) pays per covered sample and per shadow-map tap, so the
presets trade the two (measured in docs/rendering.md, "Benchmark: anima bench render"):

* ``high``: 4x MSAA, 9-tap PCF (a smooth 4x4-texel shadow kernel) — ``anima shot`` and
  the golden images;
* ``medium``: no MSAA, 4-tap PCF (3x3 texels); (llvmpipe's 2x MSAA costs about as much
  as its 4x: both shade every covered sample, so there is no 2x preset);
* ``low``: no MSAA, 1-tap PCF (one hardware-bilinear comparison: a 2x2-texel kernel) and
  1024^2 cascades (a quarter of the texels to copy and draw dynamic casters into each
  frame) — the app's default on this machine.

An explicit ``--samples`` overrides the preset's MSAA.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import AnimaError
from .renderer import RenderSettings
from .shadow import ShadowSettings


@dataclass(frozen=True)
class Quality:
    name: str
    samples: int                 # MSAA samples of the target (0: none)
    settings: RenderSettings


QUALITIES: dict[str, Quality] = {
    "high": Quality("high", 4, RenderSettings(pcf_taps=9)),
    # medium and low: the whole-scene cascade redraws the characters every other frame
    "medium": Quality("medium", 0, RenderSettings(pcf_taps=4, shadows=ShadowSettings(far_dynamic_every=2))),
    "low": Quality("low", 0, RenderSettings(pcf_taps=1, shadows=ShadowSettings(size=1024, far_dynamic_every=2))),
}
APP_DEFAULT = "low"      # `anima` and `anima bench frame` (the targets of issue 8 section 7)
SHOT_DEFAULT = "high"    # `anima shot`, `anima bench render`, the golden images


def quality(name: str) -> Quality:
    """The preset called ``name``; an AnimaError naming the choices otherwise."""
    q = QUALITIES.get(str(name).strip().lower())
    if q is None:
        raise AnimaError(f"--quality: expected one of {', '.join(QUALITIES)}, got {name!r}")
    return q


def add_quality_argument(parser, default: str) -> None:
    """``--quality`` and ``--samples`` (the latter overriding the preset's MSAA)."""
    parser.add_argument("--quality", default=default, choices=list(QUALITIES),
                        help=f"render quality preset (default {default}): MSAA and shadow filter taps")
    parser.add_argument("--samples", default=None, metavar="N",
                        help="MSAA samples, overriding the quality preset's (0: none)")


def resolve_quality(args) -> tuple[Quality, int]:
    """(preset, MSAA samples) from parsed ``--quality`` / ``--samples``."""
    from ..commands.shot import parse_samples

    q = quality(args.quality)
    samples = q.samples if args.samples is None else parse_samples(args.samples)
    return q, samples
