"""Ghosts: the real assembly modes not selected, drawn faintly beside the chosen one."""

from __future__ import annotations

import numpy as np

from app.lab.draw import label_color, primitive_color
from app.lab.session.state import SessionState, xyz
from robots import Box, Polygon, Primitive, Segment

GHOST_TINT = (255, 255, 255)
#: ghost lines are this fraction of the selected robot's thickness
GHOST_LINE_SCALE = 0.45


class Ghosts(SessionState):
    """The other real assembly modes drawn as tinted ghosts, each with a clickable ball.

    Every ghost's segments go into ONE thin line-segment node (``/ghosts/lines``), each
    ghost in its own label colour per vertex: a slider move sends one array for all ghosts.
    """

    def _draw_ghosts(self) -> None:
        assert self.fk is not None
        labels = [lab for lab in self.real_labels if lab != self.selected] if self.show_ghosts else []
        pts: list[tuple[tuple[float, float, float], tuple[float, float, float]]] = []
        cols: list[tuple[int, int, int]] = []
        radius = 0.0
        for i, lab in enumerate(labels):
            prims = self.robot.scene(self.g, self.q, np.real(self.fk.pose[self.order[lab]]))
            tint = label_color(lab)
            for p in prims:
                if isinstance(p, Segment):
                    radius = radius or p.radius
                    pts.append((p.start, p.end))
                    cols.append(self._ghost_color(p.role, tint))
            self._ghost_handle(i, lab, _anchor(prims))
        self._ghost_segments(pts, cols, radius)
        for j in range(len(labels), len(self._ghost_handles)):
            if self._ghost_handles[j].visible:
                self._ghost_handles[j].visible = False

    def _ghost_color(self, role: str, tint: tuple[int, int, int]) -> tuple[int, int, int]:
        key = (role, tint)
        c = self._ghost_colors.get(key)
        if c is None:
            c = self._ghost_colors[key] = primitive_color(role, False, tint)
        return c

    def _ghost_segments(
        self,
        pts: list[tuple[tuple[float, float, float], tuple[float, float, float]]],
        cols: list[tuple[int, int, int]],
        radius: float,
    ) -> None:
        """Write the ghosts' line node: new vertex arrays only where they changed."""
        h = self._ghost_lines
        if not pts:
            if h is not None and h.visible:
                h.visible = False
            return
        points = np.array(pts, dtype=np.float32)
        colors = np.repeat(np.array(cols, dtype=np.uint8)[:, None, :], 2, axis=1)
        thickness = 2 * radius * GHOST_LINE_SCALE
        if h is None or h.thickness != thickness:
            if h is not None:
                h.remove()
            self._ghost_lines = self.client.scene.add_line_segments(
                "/ghosts/lines", points, colors, thickness=thickness, thickness_units="world"
            )
            return
        if h.points.shape != points.shape or not np.array_equal(h.points, points):
            h.points = points
        if h.colors.shape != colors.shape or not np.array_equal(h.colors, colors):
            h.colors = colors
        if not h.visible:
            h.visible = True

    def _ghost_handle(self, i: int, label: int, position: np.ndarray) -> None:
        """The small clickable ball on a ghost's platform: click it to choose that mode
        (PaRoLa's "small circle", 4.4.1)."""
        if i >= len(self._ghost_handles):
            h = self.client.scene.add_icosphere(
                f"/ghost_handles/{i}",
                radius=0.06 * self.extent,
                color=label_color(label),
                subdivisions=2,
            )

            @h.on_click
            def _(_e: object, i: int = i) -> None:
                self.select(self._ghost_labels[i])

            self._ghost_handles.append(h)
            self._ghost_labels.append(label)
        h = self._ghost_handles[i]
        if self._ghost_labels[i] != label:
            self._ghost_labels[i] = label
            h.color = label_color(label)
        p = xyz(position)
        if h.position.tolist() != list(p):  # viser casts a value before comparing it
            h.position = p
        if not h.visible:
            h.visible = True


def _anchor(prims: list[Primitive]) -> np.ndarray:
    """Where a ghost's handle goes: the platform's centre."""
    plat = [p for p in prims if getattr(p, "role", "") == "platform"]
    pts = []
    for p in plat:
        if isinstance(p, Segment):
            pts += [p.start, p.end]
        elif isinstance(p, Polygon):
            pts += list(p.points)
        elif isinstance(p, Box):
            pts.append(p.center)
    if not pts:
        pts = [p.end for p in prims if isinstance(p, Segment)][-1:]
    return np.mean(np.array(pts, dtype=float), axis=0)
