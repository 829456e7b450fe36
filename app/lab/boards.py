"""2D plots drawn as flat "boards" in the 3D scene (complex plane, joint space, real plane).

Living in the scene (instead of a static chart) lets a student click or drag directly in a
plot, as in PaRoLa (fig. 4.10d): the board's background is clickable and a point can carry a
transform control restricted to the board's plane. A board maps data coordinates (u, v) in
``xrange`` x ``yrange`` to a ``size`` rectangle whose lower-left corner is ``origin``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import viser

AXIS_COLOR = (90, 90, 100)


class Board:
    def __init__(
        self,
        scene: viser.SceneApi,
        name: str,
        origin: tuple[float, float, float],
        size: float,
        xrange: tuple[float, float],
        yrange: tuple[float, float],
        *,
        title: str,
        xlabel: str,
        ylabel: str,
    ) -> None:
        self.scene = scene
        self.root = f"/boards/{name}"
        self.origin = np.array(origin, dtype=float)
        self.size = float(size)
        self.title, self.xlabel, self.ylabel = title, xlabel, ylabel
        self._nodes: dict[str, object] = {}
        self._click: Callable[[np.ndarray], None] | None = None
        self._pick: dict[str, tuple[np.ndarray, float, Callable[[int], None] | None]] = {}
        self._drag: dict[str, tuple[viser.TransformControlsHandle, Callable]] = {}
        self._root_node = scene.add_frame(self.root, show_axes=False)
        self.set_ranges(xrange, yrange)

    # -- coordinates ----------------------------------------------------------------

    def set_ranges(self, xrange: tuple[float, float], yrange: tuple[float, float]) -> None:
        self.xrange = (float(xrange[0]), float(xrange[1]))
        self.yrange = (float(yrange[0]), float(yrange[1]))
        self._frame()

    def to_world(self, uv: np.ndarray) -> np.ndarray:
        uv = np.asarray(uv, dtype=float)
        sx = self.size / (self.xrange[1] - self.xrange[0])
        sy = self.size / (self.yrange[1] - self.yrange[0])
        x = self.origin[0] + (uv[..., 0] - self.xrange[0]) * sx
        y = self.origin[1] + (uv[..., 1] - self.yrange[0]) * sy
        z = np.full_like(x, self.origin[2] + 0.002 * self.size)
        return np.stack([x, y, z], axis=-1)

    def to_data(self, xyz: Sequence[float]) -> np.ndarray:
        sx = (self.xrange[1] - self.xrange[0]) / self.size
        sy = (self.yrange[1] - self.yrange[0]) / self.size
        return np.array(
            [
                self.xrange[0] + (xyz[0] - self.origin[0]) * sx,
                self.yrange[0] + (xyz[1] - self.origin[1]) * sy,
            ]
        )

    @property
    def center(self) -> np.ndarray:
        return self.origin + np.array([self.size / 2, self.size / 2, 0.0])

    # -- furniture ------------------------------------------------------------------

    def _frame(self) -> None:
        s, o = self.size, self.origin
        if "bg" not in self._nodes:
            bg = self.scene.add_box(
                f"{self.root}/bg",
                color=(250, 250, 252),
                dimensions=(s, s, 0.002 * s),
                position=(o[0] + s / 2, o[1] + s / 2, o[2] - 0.002 * s),
                cast_shadow=False,
                receive_shadow=False,
            )
            bg.on_click(self._on_bg_click)
            self._nodes["bg"] = bg
            corners = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]], dtype=float) * s + o[:2]
            seg = np.stack([corners[:-1], corners[1:]], axis=1)
            seg3 = np.concatenate([seg, np.full((4, 2, 1), o[2])], axis=-1)
            self.scene.add_line_segments(
                f"{self.root}/border", seg3.astype(np.float32), AXIS_COLOR, thickness=0.004 * s
            )
            self.scene.add_label(
                f"{self.root}/title",
                self.title,
                position=(o[0], o[1] + 1.06 * s, o[2]),
                anchor="bottom-left",
                font_screen_scale=1.1,
            )
            self.scene.add_label(
                f"{self.root}/xlabel",
                self.xlabel,
                position=(o[0] + s / 2, o[1] - 0.07 * s, o[2]),
                anchor="top-center",
            )
            self.scene.add_label(
                f"{self.root}/ylabel",
                self.ylabel,
                position=(o[0] - 0.07 * s, o[1] + s / 2, o[2]),
                anchor="center-right",
            )
        ticks = {
            "x0": (f"{self.xrange[0]:.3g}", (o[0], o[1] - 0.01 * s), "top-center"),
            "x1": (f"{self.xrange[1]:.3g}", (o[0] + s, o[1] - 0.01 * s), "top-center"),
            "y0": (f"{self.yrange[0]:.3g}", (o[0] - 0.01 * s, o[1]), "center-right"),
            "y1": (f"{self.yrange[1]:.3g}", (o[0] - 0.01 * s, o[1] + s), "center-right"),
        }
        for key, (text, (x, y), anchor) in ticks.items():
            self.scene.add_label(
                f"{self.root}/tick_{key}",
                text,
                position=(x, y, o[2]),
                anchor=anchor,
                font_screen_scale=0.8,
            )

    # -- content --------------------------------------------------------------------

    def curves(
        self,
        name: str,
        polylines: Sequence[np.ndarray],
        color: tuple[int, int, int] | Sequence[tuple[int, int, int]],
        *,
        thickness: float = 0.006,
        clip: bool = True,
    ) -> None:
        """Draw (or replace) polylines ``(k, 2)`` in data coordinates as ONE scene node.

        ``color`` is one RGB for all, or one RGB per polyline.
        """
        per_line = len(color) > 0 and not isinstance(color[0], int | np.integer)
        segs, cols = [], []
        for i, line in enumerate(polylines):
            line = np.asarray(line, dtype=float)
            if len(line) < 2:
                continue
            good = np.all(np.isfinite(line), axis=-1)
            if clip:
                good &= (
                    (line[:, 0] >= self.xrange[0])
                    & (line[:, 0] <= self.xrange[1])
                    & (line[:, 1] >= self.yrange[0])
                    & (line[:, 1] <= self.yrange[1])
                )
            keep = good[:-1] & good[1:]
            if keep.any():
                w = self.to_world(line)
                segs.append(np.stack([w[:-1][keep], w[1:][keep]], axis=1))
                c = color[i] if per_line else color
                cols.append(np.broadcast_to(np.asarray(c, dtype=np.uint8), (int(keep.sum()), 2, 3)))
        key = f"curve/{name}"
        node = self._nodes.get(key)
        if not segs:
            if node is not None:
                node.visible = False  # type: ignore[attr-defined]
            return
        pts = np.concatenate(segs).astype(np.float32)
        rgb = np.concatenate(cols)
        if node is not None:  # update in place (no node re-creation on every event)
            if len(node.points) != len(pts) or not np.array_equal(node.colors, rgb):  # type: ignore[attr-defined]
                node.colors = rgb  # type: ignore[attr-defined]
            node.points = pts  # type: ignore[attr-defined]
            node.visible = True  # type: ignore[attr-defined]
            return
        if node is not None:
            node.remove()  # type: ignore[attr-defined]
        self._nodes[key] = self.scene.add_line_segments(
            f"{self.root}/{key}", pts, rgb, thickness=thickness * self.size
        )

    def points(
        self,
        name: str,
        uv: np.ndarray,
        colors: np.ndarray | tuple[int, int, int],
        *,
        size: float = 0.03,
        shape: str = "circle",
        below: bool = False,
    ) -> None:
        """Draw (or replace) a point cloud in data coordinates."""
        uv = np.asarray(uv, dtype=float).reshape(-1, 2)
        key = f"points/{name}"
        old = self._nodes.pop(key, None)
        if old is not None:
            old.remove()  # type: ignore[attr-defined]
        if len(uv) == 0:
            return
        w = self.to_world(uv).astype(np.float32)
        w[:, 2] += (-0.001 if below else 0.003) * self.size
        cols = np.broadcast_to(np.asarray(colors, dtype=np.uint8), (len(uv), 3)).copy()
        self._nodes[key] = self.scene.add_point_cloud(
            f"{self.root}/{key}",
            w,
            cols,
            point_size=size * self.size,
            point_shape=shape,
            precision="float32",
        )

    def marker(
        self,
        name: str,
        uv: Sequence[float],
        color: tuple[int, int, int],
        *,
        radius: float = 0.018,
        on_click: Callable[[], None] | None = None,
        opacity: float | None = None,
    ) -> viser.IcosphereHandle:
        """A clickable ball at ``uv`` (data coordinates), moved if it exists."""
        key = f"marker/{name}"
        w = self.to_world(np.array(uv))
        w[2] += 0.01 * self.size
        node = self._nodes.get(key)
        if node is not None and getattr(node, "_color", None) == (color, opacity, radius):
            node.position = tuple(float(v) for v in w)  # type: ignore[attr-defined]
            node.visible = True  # type: ignore[attr-defined]
            return node  # type: ignore[return-value]
        if node is not None:
            node.remove()  # type: ignore[attr-defined]
        h = self.scene.add_icosphere(
            f"{self.root}/{key}",
            radius=radius * self.size,
            color=color,
            position=w,
            subdivisions=2,
            opacity=opacity,
        )
        h._color = (color, opacity, radius)  # type: ignore[attr-defined]
        if on_click is not None:
            h.on_click(lambda _e: on_click())
        self._nodes[key] = h
        return h

    def pickable_points(
        self,
        name: str,
        uv: np.ndarray,
        colors: np.ndarray,
        on_pick: Callable[[int], None] | None,
        *,
        size: float = 0.035,
    ) -> None:
        """A cloud of markers in one message; clicking the board near marker i (within
        its size) calls ``on_pick(i)``. Used for FK solutions, which move on every event."""
        uv = np.asarray(uv, dtype=float).reshape(-1, 2)
        w = self.to_world(uv).astype(np.float32)
        w[:, 2] += 0.006 * self.size
        cols = np.asarray(colors, dtype=np.uint8).reshape(-1, 3)
        key = f"pick/{name}"
        node = self._nodes.get(key)
        self._pick[name] = (uv, size, on_pick)
        if len(uv) == 0:  # e.g. no real FK solution: hide (the client refuses empty clouds)
            if node is not None:
                node.visible = False  # type: ignore[attr-defined]
            return
        if node is not None and len(node.points) == len(w):  # type: ignore[attr-defined]
            node.points = w  # type: ignore[attr-defined]
            if not np.array_equal(node.colors, cols):  # type: ignore[attr-defined]
                node.colors = cols  # type: ignore[attr-defined]
        else:
            if node is not None:
                node.remove()  # type: ignore[attr-defined]
            self._nodes[key] = self.scene.add_point_cloud(
                f"{self.root}/{key}",
                w,
                cols,
                point_size=size * self.size,
                point_shape="circle",
                precision="float32",
            )
        if not self._nodes[key].visible:  # type: ignore[attr-defined]
            self._nodes[key].visible = True  # type: ignore[attr-defined]

    def hide(self, prefix: str) -> None:
        self.set_visible(prefix, False)

    def set_visible(self, prefix: str, visible: bool) -> None:
        """Show or hide every node whose key starts with ``prefix`` (e.g. ``"points/a"``)."""
        for key, node in self._nodes.items():
            if key.startswith(prefix):
                node.visible = visible  # type: ignore[attr-defined]

    def on_click(self, callback: Callable[[np.ndarray], None]) -> None:
        """Call ``callback(uv)`` when the board background is clicked."""
        self._click = callback

    def draggable(
        self, name: str, uv: Sequence[float], callback: Callable[[np.ndarray], None]
    ) -> viser.TransformControlsHandle:
        """A point draggable in the board plane; ``callback(uv)`` on every move."""
        w = self.to_world(np.array(uv))
        w[2] += 0.01 * self.size
        if name in self._drag:
            h, _ = self._drag[name]
            h.position = w
            self._drag[name] = (h, callback)
            return h
        h = self.scene.add_transform_controls(
            f"{self.root}/drag/{name}",
            scale=0.12 * self.size,
            active_axes=(True, True, False),
            disable_rotations=True,
            position=w,
            depth_test=False,
        )

        @h.on_update
        def _(_e: object) -> None:
            self._drag[name][1](self.to_data(h.position))

        self._drag[name] = (h, callback)
        return h

    def move_draggable(self, name: str, uv: Sequence[float]) -> None:
        if name in self._drag:
            w = self.to_world(np.array(uv))
            w[2] += 0.01 * self.size
            self._drag[name][0].position = w

    def _on_bg_click(self, event: viser.SceneNodePointerEvent) -> None:
        o, d = np.array(event.ray_origin), np.array(event.ray_direction)
        if abs(d[2]) < 1e-9:
            return
        t = (self.origin[2] - o[2]) / d[2]
        uv = self.to_data(o + t * d)
        span = np.array([self.xrange[1] - self.xrange[0], self.yrange[1] - self.yrange[0]])
        for pts, size, on_pick in self._pick.values():
            if on_pick is None or len(pts) == 0:
                continue
            dist = np.linalg.norm((pts - uv) / span, axis=-1)
            i = int(np.argmin(dist))
            if dist[i] <= size:
                on_pick(i)
                return
        if self._click is not None:
            self._click(uv)

    def remove(self) -> None:
        """Remove the board and everything under its scene path."""
        self._root_node.remove()
        self._nodes.clear()
        self._drag.clear()
