"""The complex plane of the FK solutions (thesis 3.2.1, fig. 3.6; PaRoLa 4.4.3.1).

Every solution of ``robot.complex_coordinate`` (e.g. phi) is a coloured ball that keeps its
label and colour along continuous motion (tracking in the session). Two views: the
modified-polar one (3.27), rho = rho0 + Im(phi), a ring of radius rho0 holding the real
solutions; and the cylindrical one, Re(phi) as angle and Im(phi) as height. A coordinate
that is not an angle (the Delta's z, the 5R's y) is drawn in its plain complex plane
(Re, Im), the real solutions on the real axis; the view grows to keep every solution in
sight. Complex solutions are drawn translucent (non-physical); clicking a real one selects
it.
"""

from __future__ import annotations

import functools
from typing import TYPE_CHECKING

import numpy as np

from app.lab.draw import label_color
from app.lab.panels.blocks import under_lock
from kinematics import tracking

if TYPE_CHECKING:
    from app.lab.session import Session

RHO0 = tracking.RHO0
#: above this many FK solutions only the real ones carry a σ tag on the plane (the
#: Stewart's 40 are all tagged)
MAX_TAGGED = 40
#: the newest points of each solution's trail (each move resends the trails: keep it short)
TRAIL_POINTS = 150


class ComplexPlanePanel:
    @staticmethod
    def applies(robot: object) -> bool:
        return getattr(robot, "complex_coordinate", None) is not None

    def __init__(self, session: Session) -> None:
        self.s = session
        robot = session.robot
        self.j = robot.pose_names.index(robot.complex_coordinate)
        self.angular = bool(robot.pose_angular[self.j])
        name = robot.complex_coordinate
        r = RHO0 + 2.5
        self.board = session.board(
            "complex",
            xrange=(-r, r),
            yrange=(-r, r),
            title=f"Complex plane of {name}",
            xlabel="u = ρ cos Re(φ)" if self.angular else f"Re({name}) [{robot.length_unit}]",
            ylabel="v = ρ sin Re(φ), ρ = ρ0 + Im(φ)" if self.angular else f"Im({name}) [{robot.length_unit}]",
            equal=True,
        )
        self.board.key(
            [
                ("real solution σi (its colour)", (40, 110, 200), "dot"),
                ("complex solution (pale)", _pale((40, 110, 200)), "dot"),
                ("ring ρ = ρ0: real φ" if self.angular else "real axis", (120, 120, 130), "line"),
                ("trail of each σi", (200, 120, 60), "line"),
            ]
        )
        self._span: tuple[float, float] | None = None  # (centre of Re, half side) of a linear view
        gui = session.client.gui
        with session.tabs.add_tab("Complex plane"):
            views = ["modified polar (3.27)", "cylindrical (fig. 3.6c)"] if self.angular else ["Re / Im"]
            self.view = gui.add_dropdown("Representation", views)
            self.trail = gui.add_checkbox("Trails", True)
            self.clear = gui.add_button("Clear trails")
            self.table = gui.add_markdown("")
        self.view.on_update(lambda _e: self._redraw_static())
        self.clear.on_click(lambda _e: self._clear_trails())
        self.trails: list[list[np.ndarray]] = []
        self._behind = False  #: moves came while the board was hidden (drawn when shown)
        self._color_key: bytes | None = None
        self._color_rows = np.zeros((0, 3), dtype=int)
        self.board.on_show(under_lock(session, self._on_show))
        self._redraw_static()
        session.on_change(self.update)

    def _cylindrical(self) -> bool:
        return self.view.value.startswith("cylindrical")

    def _redraw_static(self) -> None:
        if not self.angular:
            self._span = None
            self._clear_trails()
            return
        t = np.linspace(0, 2 * np.pi, 181)
        ring = np.stack([RHO0 * np.cos(t), RHO0 * np.sin(t)], axis=-1)
        self.board.curves("real-circle", [ring], (120, 120, 130), thickness=0.004)
        # reference angles 0 and pi on the ring
        self.board.curves(
            "axes", [np.array([[-RHO0 - 2, 0], [RHO0 + 2, 0]])], (200, 200, 205), thickness=0.002
        )
        self._clear_trails()

    def _clear_trails(self) -> None:
        self.trails = []
        self.board.hide("curve/trails")
        if self.s.fk is not None:
            self.update({"q"})

    def _uv(self, phi: np.ndarray) -> np.ndarray:
        if not self.angular:
            uv = np.stack([phi.real, phi.imag], axis=-1)
            self._fit(uv)
            return uv
        if not self._cylindrical():
            return tracking.modified_polar(phi)
        # cylinder seen slightly from below: angle -> u, height Im(phi) -> v (oblique)
        c = tracking.cylindrical(phi, radius=RHO0)
        return np.stack([c[..., 0], 0.35 * c[..., 1] + c[..., 2]], axis=-1)

    def _fit(self, uv: np.ndarray) -> None:
        """Grow the square view of a linear coordinate, centred on the real axis, so that every
        point of ``uv`` lies well inside it; it only shrinks when the geometry changes."""
        if not uv.size:
            return
        re, im = uv[:, 0], np.abs(uv[:, 1])
        if self._span is not None:
            cx, h = self._span
            if np.all(np.abs(re - cx) <= 0.9 * h) and np.all(im <= 0.9 * h):
                return
            lo, hi = min(re.min(), cx - h), max(re.max(), cx + h)
        else:
            lo, hi = re.min(), re.max()
        cx = float((lo + hi) / 2)
        h = float(max(0.75 * (hi - lo), im.max() / 0.75, 0.05 * max(1.0, abs(cx))))
        self._span = (cx, h)
        self.board.set_ranges((cx - h, cx + h), (-h, h))
        axis = np.array([[cx - h, 0.0], [cx + h, 0.0]])
        self.board.curves("axes", [axis], (200, 200, 205), thickness=0.002)
        self.trails = []
        self.board.hide("curve/trails")

    def update(self, changed: set[str]) -> None:
        s = self.s
        if s.fk is None:
            return
        if "geometry" in changed:
            self.trails = []
            if not self.angular:
                self._span = None
        phi = s.fk.pose[s.order, self.j]
        uv = self._uv(phi)
        real = s.fk.real[s.order]
        self._write_table(phi, real)
        if self.trail.value:
            self._extend_trails(uv)
        if self.board.visible:
            self._draw(uv, real)
        else:  # drawn when shown: a slider move computes nothing a hidden plot shows
            self._behind = True

    def _on_show(self) -> None:
        """The board is shown: draw the current solutions if moves came while it was hidden."""
        s = self.s
        if self._behind and s.fk is not None:
            self._draw(self._uv(s.fk.pose[s.order, self.j]), s.fk.real[s.order])

    def _colors(self, real: np.ndarray) -> np.ndarray:
        """Each label's colour: its own when real, washed out when complex (remembered per
        set of real labels)."""
        key = real.tobytes()
        if self._color_key != key:
            self._color_key = key
            self._color_rows = np.array(
                [label_color(lab) if real[lab] else _pale(label_color(lab)) for lab in range(len(real))]
            )
        return self._color_rows

    def _draw(self, uv: np.ndarray, real: np.ndarray) -> None:
        s = self.s
        assert s.fk is not None
        self._behind = False
        self.board.pickable_points("solutions", uv, self._colors(real), self._pick)
        self.board.marker("selected", uv[s.selected], (20, 20, 20), radius=0.012)
        # every point carries its label; with many solutions (Stewart: 40) only the real ones
        # solutions a robot reports as not found (the Stewart's paths to infinity) get no tag
        found = np.asarray(s.fk.extra.get("success", np.ones(s.fk.count, dtype=bool)))[s.order]
        tagged = [lab for lab in range(len(uv)) if found[lab] and (real[lab] or len(uv) <= MAX_TAGGED)]
        tagged.sort(key=lambda lab: not real[lab])  # the real ones' tags nearest their points
        self.board.point_labels("sigma", uv[tagged], [f"σ{lab + 1}" for lab in tagged])
        if self.trail.value and self.trails:
            self.board.curves(
                "trails",
                [np.array(tr) for tr in self.trails],
                [label_color(lab) for lab in range(len(self.trails))],
                thickness=0.004,
            )

    def _write_table(self, phi: np.ndarray, real: np.ndarray) -> None:
        rows = ["| | σ | Re | Im | |", "|---|---|---|---|---|"]
        for lab in range(len(phi)):
            r, z = bool(real[lab]), phi[lab]
            rows.append(f"| {_chip(lab, r)} | σ{lab + 1} | {z.real:+.4f} | {z.imag:+.4f} | {_KIND[r]} |")
        self.table.content = "\n".join(rows)

    def _extend_trails(self, uv: np.ndarray) -> None:
        """Append each solution's point to its trail when it moved more than 1e-3 (the
        newest :data:`TRAIL_POINTS` kept)."""
        if len(self.trails) != len(uv):
            self.trails = [[] for _ in uv]
        for lab, p in enumerate(uv):
            tr = self.trails[lab]
            if not tr or np.linalg.norm(tr[-1] - p) > 1e-3:
                tr.append(p)
                del tr[:-TRAIL_POINTS]

    def _pick(self, label: int) -> None:
        s = self.s
        if s.fk is not None and s.fk.real[s.order[label]]:
            s.select(label)
        else:
            s.notify(f"σ{label + 1} is complex: it has no physical posture.")

    def close(self) -> None:
        pass


_KIND = {True: "real", False: "complex"}


@functools.cache
def _chip(lab: int, real: bool) -> str:
    """The table's colour dot of label ``lab``."""
    rgb = label_color(lab) if real else _pale(label_color(lab))
    return '<span style="color:#{:02x}{:02x}{:02x}">●</span>'.format(*rgb)


def _pale(c: tuple[int, int, int]) -> tuple[int, int, int]:
    """Complex (non-physical) solutions are drawn washed out."""
    r, g, b = (int(0.45 * v + 0.55 * 255) for v in c)
    return r, g, b
