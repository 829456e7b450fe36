"""A session's views: the boards laid out beside the robot and the camera framing them
(:mod:`app.lab.layout` solves the placement)."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np

from app.lab import layout
from app.lab.boards import Board
from app.lab.session.state import SessionState, xyz
from robots import Box, Polygon, Primitive, Segment


class Views(SessionState):
    """Views: which boards a view shows, where they go and where the camera looks."""

    # ------------------------------------------------------------------ boards

    def board(self, name: str, **kwargs: Any) -> Board:
        """The board ``name`` (created hidden; the current view places the boards it shows)."""
        if name in self.boards:
            return self.boards[name]
        b = Board(self.client.scene, name, self.extent * 2.0, **kwargs)
        b.visible = False
        self.boards[name] = b
        self._refresh_views()
        return b

    def _measure_extent(self) -> float:
        """Half-size of the robot drawing at home (sets board sizes and camera distance); also
        keeps the drawing's bounding box for framing."""
        fk = self.robot.fk(self.g, self.q)
        real = np.flatnonzero(fk.real)
        x = np.real(fk.pose[real[0] if len(real) else 0])
        prims = self.robot.scene(self.g, self.q, x)
        self._robot_box = _bbox(prims)
        return _extent(prims)

    def _refresh_views(self) -> None:
        names = ["Robot", *[b.title for b in self.boards.values()], "All"]
        if tuple(self.view_dropdown.options) != tuple(names):
            self.view_dropdown.options = names

    def viewport(self) -> layout.Viewport:
        """The tab's canvas in CSS pixels as last reported (a 1076 x 900 desktop canvas until
        then); a change of viser's render resolution alone keeps the same viewport."""
        try:
            cam = self.client.camera
            size = (int(cam.image_width), int(cam.image_height))
        except (AttributeError, AssertionError, TypeError, ValueError):
            return layout.Viewport(1076.0, 900.0)
        if size[0] <= 0 or size[1] <= 0:
            return layout.Viewport(1076.0, 900.0)
        last = getattr(self, "_canvas", None)
        if last is None:
            dpr = layout.guess_dpr(*size)
        else:
            dpr = layout.canvas_dpr(last[0], size, last[1])
        self._canvas = (size, dpr)
        return layout.Viewport.from_canvas(*size, dpr=dpr)

    def view_boards(self, view: str) -> list[Board]:
        """The boards that ``view`` shows beside the robot."""
        if view == "All":
            return [b for b in self.boards.values() if b.in_all]
        return [b for b in self.boards.values() if b.title == view]

    def view_layout(self, view: str, vp: layout.Viewport | None = None) -> layout.ViewLayout:
        """Camera and board placement for ``view`` ("Robot", a board's title, or "All"): the
        robot and the boards in a grid filling the free canvas, boards face-on
        (:mod:`app.lab.layout`). Planar robots are seen from above, spatial ones obliquely."""
        vp = vp or self.viewport()
        if self.robot.planar:
            plane = layout.ScreenPlane.looking(np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0]))
        else:
            plane = layout.ScreenPlane.looking(np.array([1.8, -2.2, 1.4]), np.array([0.0, 0.0, 1.0]))
        lo, hi = self._robot_box
        corners = np.array(np.meshgrid(*zip(lo, hi, strict=True), indexing="ij")).reshape(3, -1).T
        if self.T_world_robot is not None:  # a panel has moved the drawing (HyReCRo climbing)
            T = self.T_world_robot
            corners = corners @ T[:3, :3].T + T[:3, 3]
            lo, hi = corners.min(axis=0), corners.max(axis=0)
        span = max(np.ptp(corners @ plane.right), np.ptp(corners @ plane.up), 1e-3)
        if not self.robot.planar:  # the near half of a 3D robot looks larger in perspective
            span *= 1.12
        boards = self.view_boards(view)
        try:
            fov = float(self.client.camera.fov)
        except (AttributeError, AssertionError, TypeError, ValueError):
            fov = np.deg2rad(50.0)
        args = (vp, plane, (lo + hi) / 2, 1.08 * span, 2.0 * self.extent, len(boards), fov)
        lay = layout.solve(*args, max((b.key_rows(2) for b in boards), default=0))
        if boards and 2.0 * self.extent / lay.world_per_px < layout.KEY_TWO_COLUMNS_PX:
            lay = layout.solve(*args, max(b.key_rows(1) for b in boards))  # narrow: one column
            lay = dataclasses.replace(lay, key_columns=1)
        return lay

    def view_camera(self, view: str) -> tuple[np.ndarray, np.ndarray, tuple[float, float, float]] | None:
        """Camera (position, look_at, up) framing ``view``."""
        if view not in ("Robot", "All") and not self.view_boards(view):
            return None
        lay = self.view_layout(view)
        return lay.position, lay.look_at, xyz(lay.up)

    def _apply_view(self) -> None:
        """Lay the chosen view out: place its boards, hide the others, move the camera."""
        view = self.view_dropdown.value
        if view not in ("Robot", "All") and not self.view_boards(view):
            return
        lay = self.view_layout(view)
        shown = self.view_boards(view)
        with self.client.atomic():
            for b in self.boards.values():
                if b not in shown:
                    b.visible = False
            for b, origin in zip(shown, lay.board_origins, strict=True):
                b.place(origin, lay.rotation, lay.world_per_px, lay.key_columns)
            self._send_camera(lay)
        self._laid_out_for = self.viewport()
        self._last_layout = lay

    def _send_camera(self, lay: layout.ViewLayout) -> None:
        cam = self.client.camera
        # viser keeps look_at - position when the position is set: position first.
        cam.up_direction = xyz(lay.up)
        cam.position = xyz(lay.position)
        cam.look_at = xyz(lay.look_at)

    def _reverted_to_initial_camera(self) -> bool:
        """A tab still starting up applies the server's initial camera (which framed the first
        tab's robot) after the camera this session sent: it then reports that camera."""
        lay = getattr(self, "_last_layout", None)
        server = getattr(self.app, "server", None)
        if lay is None or server is None:
            return False
        initial = np.asarray(server.initial_camera.look_at, dtype=float)
        reported = np.asarray(self.client.camera.look_at, dtype=float)
        tol = 1e-6 * max(self.extent, 1e-9)
        elsewhere = not np.allclose(initial, lay.look_at, atol=tol)
        return bool(elsewhere and np.allclose(reported, initial, atol=tol))

    def _on_camera(self, _cam: object) -> None:
        """Re-lay the view out when the canvas changes size (window resized, phone turned)."""
        if self._closed:
            return
        if self._reverted_to_initial_camera():
            with self.client.atomic():
                self._send_camera(self._last_layout)
            return
        if self.viewport() != getattr(self, "_laid_out_for", None):
            self._apply_view()


def _extent(prims: list[Primitive]) -> float:
    pts: list[Sequence[float] | np.ndarray] = []
    for p in prims:
        if isinstance(p, Segment):
            pts += [p.start, p.end]
        elif isinstance(p, Box | Polygon):
            pts += [p.center] if isinstance(p, Box) else list(p.points)
        else:
            pts.append(p.center)
    a = np.abs(np.array(pts, dtype=float))
    return float(max(a.max(), 1e-3)) * 1.15


def _bbox(prims: list[Primitive]) -> tuple[np.ndarray, np.ndarray]:
    """Axis-aligned bounds (lo, hi) of a drawing's points, padded by the ball radii."""
    pts: list[Sequence[float] | np.ndarray] = []
    for p in prims:
        if isinstance(p, Segment):
            pts += [p.start, p.end]
        elif isinstance(p, Box):
            c, h = np.asarray(p.center, float), np.asarray(p.size, float) / 2
            pts += [c - h, c + h]
        elif isinstance(p, Polygon):
            pts += list(p.points)
        else:
            r = float(getattr(p, "radius", 0.0))
            c = np.asarray(p.center, float)
            pts += [c - r, c + r]
    a = np.array(pts, dtype=float).reshape(-1, 3)
    return a.min(axis=0), a.max(axis=0)
