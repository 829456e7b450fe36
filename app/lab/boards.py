"""2D plots drawn as flat "boards" in the 3D scene (complex plane, joint space, real plane).

Living in the scene (instead of a static chart) lets a student click or drag directly in a
plot, as in PaRoLa (fig. 4.10d): the board's background is clickable and a point can carry a
transform control restricted to the board's plane. A board maps data coordinates (u, v) in
``xrange`` x ``yrange`` to a ``size`` x ``size`` square in its own frame (``/boards/<name>``,
lower-left corner at the frame's origin, +z toward the viewer). The session places that frame
face-on to the camera (:mod:`app.lab.layout`) and tells the board how many world units a
screen pixel is, so that its title, axis names, ticks and key keep pixel margins.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import viser
import viser.transforms as vtf

from app.lab import layout

if TYPE_CHECKING:
    from app.lab.session import Session

AXIS_COLOR = (90, 90, 100)


def _when_shown(method: Callable[..., Any]) -> Callable[..., Any]:
    """Draw now if the board is shown, else keep the latest such call per (method, name) and
    make it when the board is next shown: a hidden plot sends nothing on each slider move."""

    @functools.wraps(method)
    def wrapper(self: Board, *args: object, **kwargs: object) -> Any:
        if self._shown:
            return method(self, *args, **kwargs)
        key = (method.__name__, args[0] if args and isinstance(args[0], str) else None)
        self._deferred.pop(key, None)  # the latest call goes last: replayed in call order
        self._deferred[key] = (method, args, kwargs)
        return None

    return wrapper


#: keys: (text, RGB, kind) with kind "line", "dot" or "area"
KeyEntry = tuple[str, tuple[int, int, int], str]
#: a point in data coordinates (u, v)
UV = Sequence[float] | np.ndarray
Anchor = Literal[
    "top-left",
    "top-center",
    "top-right",
    "center-left",
    "center-center",
    "center-right",
    "bottom-left",
    "bottom-center",
    "bottom-right",
]
PointShape = Literal["square", "diamond", "circle", "rounded", "sparkle"]


class Board:
    def __init__(
        self,
        scene: viser.SceneApi,
        name: str,
        size: float,
        xrange: tuple[float, float],
        yrange: tuple[float, float],
        *,
        title: str,
        xlabel: str,
        ylabel: str,
        equal: bool = False,
    ) -> None:
        self.scene = scene
        self.root = f"/boards/{name}"
        self.size = float(size)
        self.title, self.xlabel, self.ylabel = title, xlabel, ylabel
        self.equal = equal
        #: shown in the "All" view (a board that only a running tool fills may opt out)
        self.in_all = True
        self.key_entries: list[KeyEntry] = []
        self.key_columns = 2  # one under a narrow plot (the layout decides)
        #: lines of text centred in the square (:meth:`note`)
        self.note_lines: list[str] = []
        self._px = 0.003 * self.size  # world units per screen pixel (set by ``place``)
        self._R = np.eye(3)
        self._t = np.zeros(3)
        self._nodes: dict[str, viser.SceneNodeHandle] = {}
        #: what each label and marker node shows, to move it instead of re-creating it
        self._label_text: dict[str, tuple[str, str, float]] = {}
        self._marker_style: dict[str, tuple[tuple[int, int, int], float | None, float]] = {}
        #: per tag set (:meth:`point_labels`): the points (px) and texts it was laid out for
        self._tags_at: dict[str, tuple[np.ndarray, tuple[list[str], float]]] = {}
        self._click: Callable[[np.ndarray], None] | None = None
        self._pick: dict[str, tuple[np.ndarray, float, Callable[[int], None] | None]] = {}
        self._drag: dict[str, tuple[viser.TransformControlsHandle, Callable[[np.ndarray], None]]] = {}
        #: drawing calls made while the board was hidden (see :func:`_when_shown`)
        self._deferred: dict[tuple[str, str | None], tuple[Callable[..., None], tuple, dict]] = {}
        self._shown = True
        self._show_callbacks: list[Callable[[], None]] = []
        self._hide_callbacks: list[Callable[[], None]] = []
        self._root_node = scene.add_frame(self.root, show_axes=False)
        self.set_ranges(xrange, yrange)

    # -- placement --------------------------------------------------------------------

    def place(
        self, origin: np.ndarray, rotation: np.ndarray, world_per_px: float, key_columns: int = 2
    ) -> None:
        """Put the lower-left corner at world ``origin`` with axes ``rotation`` (columns:
        board x, y, z in the world) and lay the labels out for ``world_per_px``."""
        self._R = np.asarray(rotation, dtype=float)
        self._t = np.asarray(origin, dtype=float)
        self._root_node.wxyz = vtf.SO3.from_matrix(self._R).wxyz.astype(float)
        self._root_node.position = self._t.astype(float)
        if abs(world_per_px - self._px) > 1e-9 * self.size or key_columns != self.key_columns:
            self._px = float(world_per_px)
            self.key_columns = key_columns
            self.key(self.key_entries)  # the key's columns depend on the plot's pixel size
            self._furniture()
        self.visible = True

    @property
    def visible(self) -> bool:
        return self._shown

    @visible.setter
    def visible(self, value: bool) -> None:
        was = self._shown
        self._shown = bool(value)
        if self._shown:
            deferred, self._deferred = self._deferred, {}
            for method, args, kwargs in deferred.values():
                method(self, *args, **kwargs)
        self._root_node.visible = bool(value)
        if self._shown and not was:
            for callback in self._show_callbacks:
                callback()
        if was and not self._shown:
            for callback in self._hide_callbacks:
                callback()

    def on_show(self, callback: Callable[[], None]) -> None:
        """Call ``callback()`` each time the board goes from hidden to shown."""
        self._show_callbacks.append(callback)

    def on_hide(self, callback: Callable[[], None]) -> None:
        """Call ``callback()`` each time the board goes from shown to hidden."""
        self._hide_callbacks.append(callback)

    @property
    def center(self) -> np.ndarray:
        """World position of the square's centre."""
        return self._t + self._R @ np.array([self.size / 2, self.size / 2, 0.0])

    def corners_world(self) -> np.ndarray:
        """The square's four corners in the world (for the gallery's geometric checks)."""
        local = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=float) * self.size
        return self._t + local @ self._R.T

    def key_rows(self, columns: int) -> int:
        return -(-len(self.key_entries) // columns)

    # -- coordinates ----------------------------------------------------------------

    def set_ranges(self, xrange: tuple[float, float], yrange: tuple[float, float]) -> None:
        xr = (float(xrange[0]), float(xrange[1]))
        yr = (float(yrange[0]), float(yrange[1]))
        if not (np.all(np.isfinite(xr + yr)) and xr[1] > xr[0] and yr[1] > yr[0]):
            raise ValueError(f"board {self.root}: empty or non-finite range {xr} x {yr}")
        if self.equal:  # one data unit is the same length along u and v (positions)
            half = max(xr[1] - xr[0], yr[1] - yr[0]) / 2
            cx, cy = (xr[0] + xr[1]) / 2, (yr[0] + yr[1]) / 2
            xr, yr = (cx - half, cx + half), (cy - half, cy + half)
        self.xrange, self.yrange = xr, yr
        self._furniture()

    def to_world(self, uv: np.ndarray) -> np.ndarray:
        """Board-frame coordinates (x, y in [0, size], z just above the face) of data ``uv``."""
        uv = np.asarray(uv, dtype=float)
        sx = self.size / (self.xrange[1] - self.xrange[0])
        sy = self.size / (self.yrange[1] - self.yrange[0])
        x = (uv[..., 0] - self.xrange[0]) * sx
        y = (uv[..., 1] - self.yrange[0]) * sy
        z = np.full_like(x, 0.002 * self.size)
        return np.stack([x, y, z], axis=-1)

    def to_data(self, xyz: Sequence[float] | np.ndarray) -> np.ndarray:
        """Data coordinates of a board-frame point."""
        sx = (self.xrange[1] - self.xrange[0]) / self.size
        sy = (self.yrange[1] - self.yrange[0]) / self.size
        return np.array([self.xrange[0] + xyz[0] * sx, self.yrange[0] + xyz[1] * sy])

    def inside(self, uv: np.ndarray) -> np.ndarray:
        """Mask of the data points ``uv`` (..., 2) that lie in the frame."""
        uv = np.asarray(uv, dtype=float)
        return (
            np.all(np.isfinite(uv), axis=-1)
            & (uv[..., 0] >= self.xrange[0])
            & (uv[..., 0] <= self.xrange[1])
            & (uv[..., 1] >= self.yrange[0])
            & (uv[..., 1] <= self.yrange[1])
        )

    # -- furniture ------------------------------------------------------------------

    def _label(
        self, key: str, text: str, xy: tuple[float, float], anchor: Anchor, scale: float = 0.85
    ) -> None:
        pos = (float(xy[0]), float(xy[1]), 0.0)
        node = self._nodes.get(f"label/{key}")
        if node is not None:  # changed in place (a new node would flicker, and cost more)
            if self._label_text.get(key) != (text, anchor, scale):
                assert isinstance(node, viser.LabelHandle)
                node.text, node.anchor, node.font_screen_scale = text, anchor, scale
                self._label_text[key] = (text, anchor, scale)
            node.position = pos
            return
        h = self.scene.add_label(
            f"{self.root}/label/{key}",
            text,
            position=pos,
            anchor=anchor,
            font_screen_scale=scale,
        )
        self._label_text[key] = (text, anchor, scale)
        self._nodes[f"label/{key}"] = h

    def _frame(self) -> None:
        s = self.size
        if "bg" in self._nodes:
            return
        bg = self.scene.add_box(
            f"{self.root}/bg",
            color=(250, 250, 252),
            dimensions=(s, s, 0.002 * s),
            position=(s / 2, s / 2, -0.002 * s),
            cast_shadow=False,
            receive_shadow=False,
        )
        bg.on_click(self._on_bg_click)
        self._nodes["bg"] = bg
        corners = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]], dtype=float) * s
        seg = np.stack([corners[:-1], corners[1:]], axis=1)
        seg3 = np.concatenate([seg, np.zeros((4, 2, 1))], axis=-1)
        self.scene.add_line_segments(
            f"{self.root}/border", seg3.astype(np.float32), AXIS_COLOR, thickness=0.004 * s
        )

    @_when_shown
    def _furniture(self) -> None:
        """Frame, title, axis names, end ticks and key, kept at pixel offsets from the square:
        title and the v name above, u ticks and name below, v ticks left, the key under all."""
        self._frame()
        s, k = self.size, self._px
        self._label("title", self.title, (0.0, s + 26 * k), "bottom-left", 1.0)
        self._label("ylabel", f"↑ {self.ylabel}", (0.0, s + 5 * k), "bottom-left", 0.8)
        self._label("xlabel", f"{self.xlabel} →", (s / 2, -20 * k), "top-center", 0.8)
        self._label("tick_x0", f"{self.xrange[0]:.3g}", (0.0, -4 * k), "top-left", 0.7)
        self._label("tick_x1", f"{self.xrange[1]:.3g}", (s, -4 * k), "top-right", 0.7)
        self._label("tick_y0", f"{self.yrange[0]:.3g}", (-4 * k, 0.0), "bottom-right", 0.7)
        self._label("tick_y1", f"{self.yrange[1]:.3g}", (-4 * k, s), "top-right", 0.7)
        self._draw_key()
        self._draw_note()

    def note(self, lines: Sequence[str]) -> None:
        """A short message centred in the square, one label per line (e.g. what to do while
        the plot is still empty); no lines remove it."""
        self.note_lines = list(lines)
        self._draw_note()

    def _draw_note(self) -> None:
        s, k = self.size, self._px
        n = len(self.note_lines)
        for i, text in enumerate(self.note_lines):
            self._label(f"note{i}", text, (s / 2, s / 2 + ((n - 1) / 2 - i) * 18 * k), "center-center", 0.85)
            self._nodes[f"label/note{i}"].visible = True
        j = n
        while f"label/note{j}" in self._nodes:
            self._nodes[f"label/note{j}"].visible = False
            j += 1

    def key(self, entries: Sequence[KeyEntry]) -> None:
        """The plot's key: one swatch and text per entry, in two columns under the axis name."""
        self.key_entries = list(entries)
        for name in [n for n in self._nodes if n.startswith(("label/key", "keyswatch/"))]:
            self._nodes.pop(name).remove()
        self._draw_key()

    def _draw_key(self) -> None:
        s, k = self.size, self._px
        cols = self.key_columns
        for i, (text, rgb, kind) in enumerate(self.key_entries):
            row, col = divmod(i, cols)
            x0 = col * s / cols
            y = -(layout.MARGIN_BOTTOM_PX + layout.KEY_ROW_PX * (row + 0.5)) * k
            self._label(f"key{i}", text, (x0 + 20 * k, y), "center-left", 0.7)
            node: viser.SceneNodeHandle
            if kind == "line":
                seg = np.array([[[x0, y, 0.0], [x0 + 15 * k, y, 0.0]]], dtype=np.float32)
                node = self.scene.add_line_segments(
                    f"{self.root}/keyswatch/{i}", seg, rgb, thickness=0.006 * s
                )
            else:
                node = self.scene.add_box(
                    f"{self.root}/keyswatch/{i}",
                    color=rgb,
                    dimensions=(12 * k, (12 if kind == "area" else 8) * k, 0.001 * s),
                    position=(x0 + 7 * k, y, 0.0),
                    cast_shadow=False,
                    receive_shadow=False,
                )
            self._nodes[f"keyswatch/{i}"] = node

    @_when_shown
    def point_labels(self, name: str, uv: np.ndarray, texts: Sequence[str]) -> None:
        """Small text tags next to data points (e.g. σ1..σn beside the FK solutions); points
        outside the frame get none. The tags never overlap (:func:`layout_tags`): points
        closer than a tag's height share one tag ("σ2 σ3"), and a tag that its neighbours
        push away from its point is tied to it by a thin grey line. Tags earlier in
        ``texts`` get the places nearest their points."""
        uv = np.asarray(uv, dtype=float).reshape(-1, 2)
        inside = np.flatnonzero(self.inside(uv))
        px = self._px
        at = self.to_world(uv[inside])[:, :2] / px  # screen pixels
        shown = [texts[int(i)] for i in inside]
        last = self._tags_at.get(name)
        if (
            last is not None
            and last[1] == (shown, self.size / px)
            and last[0].shape == at.shape
            and (not at.size or np.abs(last[0] - at).max() <= TAG_STILL_PX)
        ):
            return  # no tag would move by more than TAG_STILL_PX: the drawn tags stay
        self._tags_at[name] = (at, (shown, self.size / px))
        places = layout_tags(at, shown, frame=self.size / px)
        leaders = []
        for n, tag in enumerate(places):
            xy = (tag.corner[0] * px, tag.corner[1] * px)
            self._label(f"tag_{name}_{n}", tag.text, xy, tag.anchor, TAG_SCALE)
            self._nodes[f"label/tag_{name}_{n}"].visible = True
            if tag.pushed:
                ends = np.array([tag.point, tag.corner]) * px
                leaders.append(np.array([self.to_data(e) for e in ends]))
        self.curves(f"tag-leaders-{name}", leaders, (110, 110, 120), thickness=0.003, clip=False)
        j = len(places)
        while f"label/tag_{name}_{j}" in self._nodes:
            self._nodes[f"label/tag_{name}_{j}"].visible = False
            j += 1

    # -- content --------------------------------------------------------------------

    @_when_shown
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
                node.visible = False
            return
        pts = np.concatenate(segs).astype(np.float32)
        rgb = np.concatenate(cols)
        if isinstance(node, viser.LineSegmentsHandle):  # update in place (no node re-creation)
            if len(node.points) != len(pts) or not np.array_equal(node.colors, rgb):
                node.colors = rgb
            node.points = pts
            node.visible = True
            return
        self._nodes[key] = self.scene.add_line_segments(
            f"{self.root}/{key}", pts, rgb, thickness=thickness * self.size
        )

    @_when_shown
    def points(
        self,
        name: str,
        uv: np.ndarray,
        colors: np.ndarray | tuple[int, int, int],
        *,
        size: float = 0.03,
        shape: PointShape = "circle",
        below: bool = False,
    ) -> None:
        """Draw (or replace) a point cloud in data coordinates."""
        uv = np.asarray(uv, dtype=float).reshape(-1, 2)
        key = f"points/{name}"
        old = self._nodes.pop(key, None)
        if old is not None:
            old.remove()
        cols = np.broadcast_to(np.asarray(colors, dtype=np.uint8), (len(uv), 3))
        inside = self.inside(uv)  # nothing is drawn outside the frame
        uv, cols = uv[inside], cols[inside].copy()
        if len(uv) == 0:
            return
        w = self.to_world(uv).astype(np.float32)
        half = 0.5 * size * self.size  # a dot on the edge would stick out of the frame by this
        w[:, :2] = np.clip(w[:, :2], half, self.size - half)
        w[:, 2] += (-0.001 if below else 0.003) * self.size
        self._nodes[key] = self.scene.add_point_cloud(
            f"{self.root}/{key}",
            w,
            cols,
            point_size=size * self.size,
            point_shape=shape,
            precision="float32",
        )

    def cells(
        self,
        name: str,
        u: np.ndarray,
        v: np.ndarray,
        mask: np.ndarray,
        color: tuple[int, int, int],
        *,
        size: float,
    ) -> None:
        """The cells ``mask[i, j]`` of the grid ``u[i], v[j]`` (a sampled slice) as squares of
        ``size`` under the curves (:meth:`points`, which draws only on a shown board)."""
        U, V = np.meshgrid(u, v, indexing="ij")
        self.points(name, np.stack([U[mask], V[mask]], -1), color, size=size, shape="square", below=True)

    @_when_shown
    def marker(
        self,
        name: str,
        uv: UV,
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
        shown = bool(self.inside(np.asarray(uv, dtype=float)))
        node = self._nodes.get(key)
        style = (color, opacity, radius)
        if isinstance(node, viser.IcosphereHandle) and self._marker_style.get(name) == style:
            node.position = w.astype(float)
            node.visible = shown
            return node
        if node is not None:
            node.remove()
        h = self.scene.add_icosphere(
            f"{self.root}/{key}",
            radius=radius * self.size,
            color=color,
            position=w,
            subdivisions=2,
            opacity=opacity,
            visible=shown,
        )
        self._marker_style[name] = style
        if on_click is not None:
            h.on_click(lambda _e: on_click())
        self._nodes[key] = h
        return h

    @_when_shown
    def solution_markers(self, s: Session, coords: Callable[[np.ndarray], UV]) -> None:
        """One clickable ball per real FK solution of session ``s`` at ``coords(pose)`` (data
        coordinates), in its label's colour, the selected one larger; a click selects it."""
        from app.lab.draw import label_color

        fk, order = s.fk, s.order
        if fk is None:
            return
        for lab in range(fk.count):
            idx = order[lab]
            if not fk.real[idx]:
                self.hide(f"marker/sol{lab}")
                continue
            self.marker(
                f"sol{lab}",
                coords(np.real(fk.pose[idx])),
                label_color(lab),
                radius=0.026 if lab == s.selected else 0.016,
                on_click=functools.partial(s.select, lab),
            )

    @_when_shown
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
        # points outside the frame are parked, invisible, at the lower-left corner (the cloud
        # keeps one point per solution so that updates stay in place)
        out = ~self.inside(uv)
        w[out] = (0.0, 0.0, -0.01 * self.size)
        cols = cols.copy()
        cols[out] = (250, 250, 252)
        key = f"pick/{name}"
        node = self._nodes.get(key)
        self._pick[name] = (uv, size, on_pick)
        if len(uv) == 0:  # e.g. no real FK solution: hide (the client refuses empty clouds)
            if node is not None:
                node.visible = False
            return
        if isinstance(node, viser.PointCloudHandle) and len(node.points) == len(w):
            node.points = w
            if not np.array_equal(node.colors, cols):
                node.colors = cols
        else:
            if node is not None:
                node.remove()
            self._nodes[key] = self.scene.add_point_cloud(
                f"{self.root}/{key}",
                w,
                cols,
                point_size=size * self.size,
                point_shape="circle",
                precision="float32",
            )
        if not self._nodes[key].visible:
            self._nodes[key].visible = True

    def hide(self, prefix: str) -> None:
        self.set_visible(prefix, False)

    @_when_shown
    def set_visible(self, prefix: str, visible: bool) -> None:
        """Show or hide every node whose key starts with ``prefix`` (e.g. ``"points/a"``)."""
        for key, node in self._nodes.items():
            if key.startswith(prefix):
                node.visible = visible

    def on_click(self, callback: Callable[[np.ndarray], None] | None) -> Callable[[np.ndarray], None] | None:
        """Call ``callback(uv)`` when the board background is clicked; returns the callback
        it replaces (a panel that takes the clicks over hands them back with it)."""
        previous, self._click = self._click, callback
        return previous

    def draggable(
        self, name: str, uv: UV, callback: Callable[[np.ndarray], None]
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

        def moved(_e: object) -> None:
            self._drag[name][1](self.to_data(h.position))

        h.on_update(moved)
        self._drag[name] = (h, callback)
        return h

    @_when_shown
    def move_draggable(self, name: str, uv: UV) -> None:
        if name in self._drag:
            w = self.to_world(np.array(uv))
            w[2] += 0.01 * self.size
            self._drag[name][0].position = w

    def _on_bg_click(self, event: viser.SceneNodePointerEvent) -> None:
        # the ray in the board's frame, then its intersection with the face z = 0
        o = self._R.T @ (np.array(event.ray_origin) - self._t)
        d = self._R.T @ np.array(event.ray_direction)
        if abs(d[2]) < 1e-9:
            return
        t = -o[2] / d[2]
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
        self._label_text.clear()
        self._marker_style.clear()
        self._tags_at.clear()
        self._drag.clear()


#: font scale of the point tags, and their box on the screen at that scale (px): the
#: height of a line and the width of a character (measured on the gallery's screenshots)
TAG_SCALE = 0.65
TAG_H, TAG_CHAR_W, TAG_GAP = 11.0, 6.5, 6.0
#: points closer than this (px) share one tag
TAG_SAME = 4.0
#: tags are laid out again (:func:`layout_tags`) once one of their points has moved more
#: than this (px) since the last layout; below it the drawn tags stay where they are
TAG_STILL_PX = 1.0


@dataclass(frozen=True)
class TagPlace:
    """Where one point tag goes (screen pixels in the board's frame)."""

    text: str
    point: tuple[float, float]  #: the (first) point it names
    corner: tuple[float, float]  #: the label's anchor point
    anchor: Anchor
    pushed: bool  #: moved off its first place by a neighbour (drawn with a leader line)


def layout_tags(points: np.ndarray, texts: Sequence[str], frame: float = np.inf) -> list[TagPlace]:
    """Non-overlapping places for the tags ``texts`` of ``points (n, 2)`` (screen pixels):
    points within :data:`TAG_SAME` of an earlier one join its tag; each tag, in order, takes
    the first free place of: right of its point, left of it, then one row up or down on
    either side, then rows further out (a column beside a cluster). A tag with no free place
    within eight rows takes its first place (overlapping). A place within two rows and inside
    the board's square (side ``frame`` px) is preferred to one that runs past its edge. More
    than three points in one place get one tag "σ17 σ19 +4"."""
    groups: list[list[int]] = []
    for i in range(len(points)):
        near = [g for g in groups if np.max(np.abs(points[g[0]] - points[i])) < TAG_SAME]
        if near:
            near[0].append(i)
        else:
            groups.append([i])
    boxes: list[tuple[float, float, float, float]] = []
    out = []
    for g in groups:
        names = [texts[i] for i in g]
        # a pile of more than three (a symmetric design's multiple modes): the table lists all
        text = " ".join(names) if len(names) <= 3 else f"{names[0]} {names[1]} +{len(names) - 2}"
        x, y = (float(v) for v in points[g[0]])
        candidates = list(_tag_boxes(x, y, TAG_CHAR_W * len(text)))
        free = [c for c in candidates if not any(_overlap(c[1], b) for b in boxes)]
        framed = [
            c
            for c in free
            if abs(c[0]) <= 2 and c[1][0] >= 0 and c[1][2] <= frame and c[1][1] >= 0 and c[1][3] <= frame
        ]
        row, box = (framed or free or candidates)[0]
        boxes.append(box)
        right = box[0] >= x
        corner = (box[0], box[1]) if right else (box[2], box[1])
        out.append(TagPlace(text, (x, y), corner, "bottom-left" if right else "bottom-right", row != 0))
    return out


def _tag_boxes(x: float, y: float, w: float) -> Iterator[tuple[int, tuple[float, float, float, float]]]:
    """(row, box (x0, y0, x1, y1)) of the places of a tag ``w`` px wide of the point (x, y),
    nearest first."""
    for k in range(9):
        for r in [0] if k == 0 else [k, -k]:
            for side in (1, -1):
                x0 = x + TAG_GAP if side > 0 else x - TAG_GAP - w
                y0 = y + TAG_GAP + r * TAG_H if r >= 0 else y - TAG_GAP + r * TAG_H
                yield r, (x0, y0, x0 + w, y0 + TAG_H)


def _overlap(a: tuple[float, float, float, float], b: tuple[float, float, float, float]) -> bool:
    return not (a[2] <= b[0] or b[2] <= a[0] or a[3] <= b[1] or b[3] <= a[1])
