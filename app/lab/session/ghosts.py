"""Ghosts: the real assembly modes not selected, drawn faintly beside the chosen one."""

from __future__ import annotations

import numpy as np

from app.lab.draw import RobotDrawing, label_color
from app.lab.session.state import SessionState, xyz
from robots import Box, Polygon, Primitive, Segment

GHOST_TINT = (255, 255, 255)


class Ghosts(SessionState):
    """The other real assembly modes drawn as tinted ghosts, each with a clickable ball."""

    def _draw_ghosts(self) -> None:
        assert self.fk is not None
        labels = [lab for lab in self.real_labels if lab != self.selected] if self.show_ghosts else []
        for i, lab in enumerate(labels):
            prims = self.robot.scene(self.g, self.q, np.real(self.fk.pose[self.order[lab]]))
            tint = label_color(lab)
            if i < len(self._ghosts):
                self._ghosts[i].tint = tint
                self._ghosts[i].update(prims)
                self._ghosts[i].set_visible(True)
            else:
                self._ghosts.append(
                    RobotDrawing(self.client.scene, f"/ghosts/{i}", prims, tint=tint, line_scale=0.45)
                )
            self._ghost_handle(i, lab, _anchor(prims))
        for j in range(len(labels), len(self._ghosts)):
            self._ghosts[j].set_visible(False)
            if j < len(self._ghost_handles):
                self._ghost_handles[j].visible = False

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
        self._ghost_labels[i] = label
        h.color = label_color(label)
        h.position = xyz(position)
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
