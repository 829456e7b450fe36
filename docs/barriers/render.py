"""Pictures of interior-barrier results in the convention of thesis figs. 7.9-7.15.

    .venv/bin/python docs/barriers/render.py result.npz out.png

``result.npz`` is the npz export of a barrier job (``GET /api/v1/jobs/{id}/points?format=npz``)
or of :func:`app.barriers.export_barriers`. The workspace nodes are shaded by their number of
self-motion manifolds N(g) (darker = more; for the HyReCRo the number of IK branches with a
non-empty R_f), interior barrier points are blue with a short red vector towards the
forbidden side, boundary points black. No maths: every drawn array is in the file.
"""

from __future__ import annotations

import sys

import numpy as np
from PIL import Image, ImageDraw

SHADES = [
    (255, 255, 255),
    (225, 232, 250),
    (200, 215, 245),
    (175, 198, 240),
    (150, 180, 235),
    (125, 162, 228),
    (100, 145, 220),
    (80, 128, 212),
    (60, 110, 205),
]
MARGIN = 60
#: shortest red vector drawn (pixels), so that its direction can be read
ARROW_MIN_PX = 10.0


def render(z: dict, out: str, width: int = 900) -> None:
    lo, hi, counts = np.asarray(z["grid_min"]), np.asarray(z["grid_max"]), np.asarray(z["counts"])
    manifolds = np.asarray(z["manifolds"])
    axes = [str(a) for a in z["axes"]]
    scale = width / float(hi[0] - lo[0])
    height = int(round((hi[1] - lo[1]) * scale))
    img = Image.new("RGB", (width + 2 * MARGIN, height + 2 * MARGIN), "white")
    d = ImageDraw.Draw(img)

    def px(p: np.ndarray) -> tuple[float, float]:
        return MARGIN + (p[0] - lo[0]) * scale, MARGIN + height - (p[1] - lo[1]) * scale

    step = (hi - lo) / (counts - 1)
    for i in range(int(counts[0])):
        for j in range(int(counts[1])):
            c = int(manifolds[i, j])
            if c:
                x0, y0 = px(lo + step * (np.array([i, j]) - 0.5))
                x1, y1 = px(lo + step * (np.array([i, j]) + 0.5))
                d.rectangle([x0, y1, x1, y0], fill=SHADES[min(c, len(SHADES) - 1)])
    arrow = max(0.9 * min(step) * scale, ARROW_MIN_PX)  # a fine grid's step is a few pixels
    for p, v, inner in zip(
        np.asarray(z["point"]), np.asarray(z["direction"]), np.asarray(z["interior"]), strict=True
    ):
        x, y = px(p)
        u = v / max(float(np.linalg.norm(v)), 1e-300)
        if inner:
            d.line([(x, y), (x + arrow * u[0], y - arrow * u[1])], fill=(220, 30, 30), width=2)
            d.ellipse([x - 2, y - 2, x + 2, y + 2], fill=(20, 40, 220))
        else:
            d.ellipse([x - 1.5, y - 1.5, x + 1.5, y + 1.5], fill=(0, 0, 0))
    d.rectangle([MARGIN, MARGIN, MARGIN + width, MARGIN + height], outline=(0, 0, 0))
    d.text((MARGIN + width / 2, MARGIN + height + 20), f"{axes[0]}  [{lo[0]:g}, {hi[0]:g}]", fill=(0, 0, 0))
    d.text((8, MARGIN + height / 2), f"{axes[1]}\n[{lo[1]:g},\n {hi[1]:g}]", fill=(0, 0, 0))
    top = int(manifolds.max())
    legend = "N(g): " + "  ".join(str(k) for k in range(1, top + 1))
    d.text(
        (MARGIN, 20),
        legend + "   blue: interior barrier, red: forbidden side, black: boundary",
        fill=(0, 0, 0),
    )
    for k in range(1, top + 1):
        x = MARGIN + 42 + 14 * (k - 1) - 4
        d.rectangle([x, 34, x + 10, 44], fill=SHADES[min(k, len(SHADES) - 1)], outline=(0, 0, 0))
    img.save(out)


if __name__ == "__main__":
    render(dict(np.load(sys.argv[1])), sys.argv[2])
