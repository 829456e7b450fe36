"""The lab scene's lighting (``Settings.lab_lighting``, ``--lighting``).

``environment`` keeps viser's default: its two directional lights plus image-based lighting
from the built-in city HDRI. ``lights`` swaps the HDRI for a hemisphere light. In a browser
that renders WebGL in software (SwiftShader: no GPU, as on thin clients, virtual machines and
headless CI), decoding the HDRI and prefiltering it (three.js's PMREM) is most of a page
open: measured on the 2-core CI machine, 3RRR lab at 1280x800, 3 page opens each, the first
click landed 10.1-11.5 s after the page was asked for with the HDRI and 4.5-6.1 s without it;
Chromium's GPU process spent 14-17 s of CPU against 3.4-6.8 s (up to 3 s after that click).

The hemisphere's intensity was chosen so that the Stewart's base disc and platform come out
at about the HDRI's brightness in the same view (mean RGB of the disc 98/105/130 with the
HDRI; 92/100/120 at intensity 6 and 118/127/151 at 10).
"""

from __future__ import annotations

from typing import Any, get_args

from app.settings import LabLighting

#: the choices of ``Settings.lab_lighting``
LIGHTINGS: tuple[str, ...] = get_args(LabLighting)

HEMISPHERE_SKY = (255, 255, 255)
HEMISPHERE_GROUND = (200, 200, 210)
HEMISPHERE_INTENSITY = 7.0


def configure_lighting(scene: Any, lighting: str) -> None:
    """Set ``lighting`` (one of :data:`LIGHTINGS`) on a viser server's ``scene`` (every tab,
    present and future)."""
    if lighting not in LIGHTINGS:
        raise ValueError(f"lab_lighting: {lighting!r} is not one of {', '.join(LIGHTINGS)}")
    if lighting == "environment":
        return  # viser's default: nothing to send
    scene.configure_environment_map(hdri=None)
    scene.add_light_hemisphere(
        "/parolab/lighting/hemisphere",
        sky_color=HEMISPHERE_SKY,
        ground_color=HEMISPHERE_GROUND,
        intensity=HEMISPHERE_INTENSITY,
    )
