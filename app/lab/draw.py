"""Draw ``robots`` scene primitives with viser, and update them in place.

A :class:`RobotDrawing` creates its nodes once (one line-segment node per role, one point
cloud for the joints, one node per box or polygon) and afterwards only sends new vertex
arrays, which keeps a slider event to a handful of small messages (viser performance tips).
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence

import numpy as np
import viser

from robots import Box, Polygon, Primitive, Segment, Sphere

#: role -> RGB of the selected robot
ROLE_COLORS: dict[str, tuple[int, int, int]] = {
    "base": (60, 66, 80),
    "link": (90, 110, 150),
    "actuator": (235, 130, 40),
    "platform": (40, 110, 220),
    "joint": (30, 30, 30),
    "foot": (60, 160, 90),
    "structure": (170, 170, 175),
    "tool": (200, 40, 160),
}

#: colours of solution labels sigma_1..sigma_k (complex plane, ghosts, lists)
LABEL_COLORS: tuple[tuple[int, int, int], ...] = (
    (228, 26, 28),
    (55, 126, 184),
    (77, 175, 74),
    (152, 78, 163),
    (255, 127, 0),
    (166, 86, 40),
    (247, 129, 191),
    (100, 100, 100),
)

#: names of :data:`LABEL_COLORS`, for legends
LABEL_COLOR_NAMES: tuple[str, ...] = ("red", "blue", "green", "purple", "orange", "brown", "pink", "grey")

COLLISION_RED = (230, 20, 20)


def label_color(i: int) -> tuple[int, int, int]:
    return LABEL_COLORS[i % len(LABEL_COLORS)]


def _mix(c: tuple[int, int, int], other: tuple[int, int, int], t: float) -> tuple[int, int, int]:
    r, g, b = (int(round((1 - t) * a + t * b)) for a, b in zip(c, other, strict=True))
    return r, g, b


def primitive_color(role: str, highlighted: bool, tint: tuple[int, int, int] | None) -> tuple[int, int, int]:
    """The RGB of a primitive of ``role``: collision red when highlighted; a ghost (``tint``
    given) takes the tint, washed out so the selected robot stands in front."""
    c = COLLISION_RED if highlighted else ROLE_COLORS.get(role, (120, 120, 120))
    return _mix(_mix(c, tint, 0.7), (255, 255, 255), 0.35) if tint is not None else c


class RobotDrawing:
    """The nodes of one robot configuration under scene path ``root``.

    ``tint`` (an RGB or None) turns it into a ghost: every colour is mixed towards the tint.
    """

    def __init__(
        self,
        scene: viser.SceneApi,
        root: str,
        primitives: Sequence[Primitive],
        *,
        tint: tuple[int, int, int] | None = None,
        line_scale: float = 1.0,
    ) -> None:
        self.scene = scene
        self.root = root
        self.tint = tint
        self.line_scale = line_scale
        self._signature = self._sig(primitives)
        self._segments: dict[str, viser.LineSegmentsHandle] = {}
        self._joints: viser.PointCloudHandle | None = None
        self._boxes: dict[str, viser.BoxHandle] = {}
        self._polys: dict[str, viser.MeshHandle] = {}
        self._highlight: set[str] = set()
        self._last_colors: tuple = (set(), tint)
        self._colors: dict[tuple[str, bool], tuple[int, int, int]] = {}
        #: the last pose/size/colour written to each box (viser casts a value before comparing)
        self._box_state: dict[str, tuple] = {}
        self._create(primitives)

    @staticmethod
    def _sig(primitives: Sequence[Primitive]) -> tuple:
        return tuple((type(p).__name__, p.name, getattr(p, "role", "")) for p in primitives)

    def _color(self, role: str, name: str = "") -> tuple[int, int, int]:
        """The RGB of a primitive (memoised until the highlight or the tint changes)."""
        key = (role, name in self._highlight)
        c = self._colors.get(key)
        if c is None:
            c = primitive_color(role, key[1], self.tint)
            self._colors[key] = c
        return c

    def _by_role(self, primitives: Sequence[Primitive]) -> dict[str, list[Segment]]:
        """Segments grouped into one node per line thickness (a role's is its first
        segment's): roles drawn equally thick share the node named after the first of them
        (one message per move instead of one per role); a ghost uses a single thin node."""
        by_role: dict[str, list[Segment]] = defaultdict(list)
        for p in primitives:
            if isinstance(p, Segment):
                by_role["all" if self.tint is not None else p.role].append(p)
        nodes: dict[str, list[Segment]] = {}
        node_of: dict[float, str] = {}  # thickness -> the role naming its node
        for role, segs in by_role.items():
            nodes.setdefault(node_of.setdefault(segs[0].radius, role), []).extend(segs)
        return nodes

    def _create(self, primitives: Sequence[Primitive]) -> None:
        by_role = self._by_role(primitives)
        for role, segs in by_role.items():
            pts, cols = self._segment_arrays(segs)
            self._segments[role] = self.scene.add_line_segments(
                f"{self.root}/{role}",
                pts,
                cols,
                thickness=2 * segs[0].radius * self.line_scale,
                thickness_units="world",
            )
        if self.tint is not None:  # ghosts: lines only, one message per update
            return
        spheres = [p for p in primitives if isinstance(p, Sphere)]
        if spheres:
            self._joints = self.scene.add_point_cloud(
                f"{self.root}/joints",
                np.array([s.center for s in spheres], dtype=np.float32),
                np.array([self._color(s.role, s.name) for s in spheres], dtype=np.uint8),
                point_size=2 * spheres[0].radius,
                point_shape="circle",
                precision="float32",
            )
        for p in primitives:
            if isinstance(p, Box):
                self._boxes[p.name] = self.scene.add_box(
                    f"{self.root}/box/{p.name}",
                    color=self._color(p.role, p.name),
                    dimensions=p.size,
                    position=p.center,
                    wxyz=p.wxyz,
                    opacity=0.35 if self.tint is not None else None,
                )
            elif isinstance(p, Polygon):
                v, f = _fan(p.points)
                self._polys[p.name] = self.scene.add_mesh_simple(
                    f"{self.root}/poly/{p.name}",
                    v,
                    f,
                    color=self._color(p.role, p.name),
                    side="double",
                    opacity=0.35 if self.tint is not None else 0.85,
                )

    def _segment_arrays(self, segs: Sequence[Segment]) -> tuple[np.ndarray, np.ndarray]:
        pts = np.array([[s.start, s.end] for s in segs], dtype=np.float32)
        return pts, self._segment_colors(segs)

    def _segment_colors(self, segs: Sequence[Segment]) -> np.ndarray:
        return np.array([[self._color(s.role, s.name)] * 2 for s in segs], dtype=np.uint8)

    def update(self, primitives: Sequence[Primitive], highlight: set[str] | None = None) -> None:
        """Move the nodes to a new configuration; recreate them if the structure changed.
        Only arrays and values that differ from the last ones written are sent."""
        self._highlight = set(highlight or ())
        recolor = (self._highlight, self.tint) != self._last_colors
        if recolor:
            self._colors = {}
        if self._sig(primitives) != self._signature:
            self.remove()
            self._signature = self._sig(primitives)
            self._last_colors = (set(self._highlight), self.tint)
            self._create(primitives)
            return
        self._last_colors = (set(self._highlight), self.tint)
        for role, segs in self._by_role(primitives).items():
            h = self._segments[role]
            pts = np.array([[s.start, s.end] for s in segs], dtype=np.float32)
            if not np.array_equal(h.points, pts):
                h.points = pts
            if recolor:
                h.colors = self._segment_colors(segs)
        spheres = [p for p in primitives if isinstance(p, Sphere)]
        if spheres and self._joints is not None:
            pts = np.array([s.center for s in spheres], dtype=np.float32)
            if not np.array_equal(self._joints.points, pts):
                self._joints.points = pts
            if recolor:
                self._joints.colors = np.array([self._color(s.role, s.name) for s in spheres], dtype=np.uint8)
        for p in primitives:
            if isinstance(p, Box) and p.name in self._boxes:
                state = (p.center, p.wxyz, p.size, self._color(p.role, p.name))
                if self._box_state.get(p.name) != state:
                    box = self._boxes[p.name]
                    box.position, box.wxyz, box.dimensions, box.color = state
                    self._box_state[p.name] = state
            elif isinstance(p, Polygon) and p.name in self._polys:
                poly = self._polys[p.name]
                v = np.asarray(p.points, dtype=np.float32)
                if not np.array_equal(poly.vertices, v):
                    poly.vertices = v
                if recolor:
                    poly.color = self._color(p.role, p.name)

    def set_visible(self, visible: bool) -> None:
        if getattr(self, "_visible", True) == visible:
            return
        self._visible = visible
        for h in (*self._segments.values(), *self._boxes.values(), *self._polys.values()):
            h.visible = visible
        if self._joints is not None:
            self._joints.visible = visible

    def remove(self) -> None:
        for h in (*self._segments.values(), *self._boxes.values(), *self._polys.values()):
            h.remove()
        if self._joints is not None:
            self._joints.remove()
        self._segments, self._boxes, self._polys, self._joints = {}, {}, {}, None


def _fan(points: Sequence[Sequence[float]]) -> tuple[np.ndarray, np.ndarray]:
    v = np.asarray(points, dtype=np.float32)
    f = np.array([[0, i, i + 1] for i in range(1, len(v) - 1)], dtype=np.uint32)
    return v, f
