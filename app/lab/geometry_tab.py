"""The lab's Geometry tab: every design parameter of the robot, live.

One number box per scalar field and per element of a tuple field (the 3RRR's a1..a3 and
b1..b3), one [x, y, z] row per point of a point field (the Stewart's A1..A6, B1..B6). Each
box is labelled with its unit and carries the field's one-line meaning as a hint; both come
from the geometry dataclass (:func:`robots.geometry_entries`). An edit asks
:meth:`Session.set_geometry` for the new design; a refused value is explained in words under
the boxes and its box goes back to the current design. No maths here.
"""

from __future__ import annotations

import functools
import math
from typing import TYPE_CHECKING, Any

import numpy as np

from app.lab.guard import set_value
from robots import GeometryEntry, geometry_entries

if TYPE_CHECKING:
    import viser

    from app.lab.session import Session

VECTOR_STEP = 1e-3
UNIT_NAMES = {
    "u": "arbitrary length units (u)",
    "m": "metres (m)",
    "cm": "centimetres (cm)",
    "rad": "radians",
}


def step_for(value: float) -> float:
    """Arrow step of a box: about 1/1000 of the value (so the box shows four significant
    digits), 0.001 for a zero value."""
    v = abs(float(value))
    return 10.0 ** (math.floor(math.log10(v)) - 3) if v > 0 else 1e-3


class GeometryTab:
    """Builds the tab's widgets in the current GUI container (the caller opens the tab)."""

    def __init__(self, session: Session) -> None:
        self.s = session
        gui = session.client.gui
        g = session.g
        self.entries: tuple[GeometryEntry, ...] = geometry_entries(g)
        units = sorted({e.unit for e in self.entries if e.unit})
        gui.add_markdown(
            "Design parameters (thesis notation), in "
            + ", ".join(UNIT_NAMES.get(u, u) for u in units)
            + ". Hover a label for its meaning; invalid values are refused."
        )
        self.handles: dict[str, viser.GuiInputHandle[Any]] = {}
        for e in self.entries:
            label = f"{e.label} [{e.unit}]" if e.unit else e.label
            hint = f"{e.label}: {e.doc}" if e.doc else None
            v = e.value(g)
            h: viser.GuiInputHandle[Any]
            if isinstance(v, tuple):
                # three narrow boxes: millimetre steps (three decimals) keep them readable
                vh = gui.add_vector3(label, _vec3(v), step=VECTOR_STEP, hint=hint)
                vh.precision = 3
                h = vh
            else:
                h = gui.add_number(label, float(v), step=step_for(float(v)), hint=hint)
            h.on_update(functools.partial(self._edited, e))
            self.handles[e.label] = h
        self.error = gui.add_markdown("")
        session.on_change(self.update)

    @property
    def scalar_handles(self) -> dict[str, viser.GuiInputHandle[Any]]:
        """``{field name: box}`` of the scalar fields (the preset menu writes them)."""
        return {e.field: self.handles[e.label] for e in self.entries if e.index is None}

    def message(self) -> str:
        return str(self.error.content).removeprefix("**Refused:** ")

    def _edited(self, entry: GeometryEntry, event: Any) -> None:
        if event.client is None:  # written by the server (this tab's sync, a preset)
            return
        h = self.handles[entry.label]
        value = tuple(float(c) for c in h.value) if entry.vector else float(h.value)
        if self.s.set_geometry(entry.replaced(self.s.g, value), notify=False):
            self.error.content = ""
            return
        reason = self.s.geometry_error
        if entry.index is not None and reason.startswith(f"{entry.field} "):
            reason = entry.label + reason.removeprefix(entry.field)  # "b must be" -> "b1 must be"
        self.error.content = f"**Refused:** {reason}"
        self.s.notify(f"Invalid geometry: {reason}")
        self._write(entry)  # back to the design in force

    def _write(self, entry: GeometryEntry) -> None:
        v = entry.value(self.s.g)
        h = self.handles[entry.label]
        set_value(h, _vec3(v) if isinstance(v, tuple) else float(v))

    def update(self, changed: set[str]) -> None:
        """Show the design in force after any geometry change (an edit, a preset, a panel)."""
        if "geometry" not in changed:
            return
        for e in self.entries:
            current = np.asarray(self.handles[e.label].value, dtype=float)
            if not np.array_equal(current, np.asarray(e.value(self.s.g), dtype=float)):
                self._write(e)


def _vec3(v: tuple[float, float, float]) -> tuple[float, float, float]:
    return float(v[0]), float(v[1]), float(v[2])
