"""Research panel: second-order Taylor stability of an isolated singularity (thesis 3.6).

For a robot with a ``taylor_stability`` analysis (2RPR-PR, 3RPR, 2UPS-U): choose one of
its isolated singular points and the one or two parameters to perturb; the panel shows the
predicted sign map of omega over (dp1, dp2) (blue: the point opens into a closed curve,
red: it disappears), a handle to drag the perturbation, and, for the dragged perturbation,
the predicted ellipse (3.62) next to the exact perturbed locus in the output plane and their
images in the input plane, with the cusp count. A point where the method does not apply
(the 2UPS-U of 3.6.4) says why. The numbers come from ``robot.taylor_stability``; the panel
only draws them (in a background worker: a drag asks for one recomputation at a time).
"""

from __future__ import annotations

import threading
from typing import TYPE_CHECKING, Any

import numpy as np

from app.lab.guard import set_value
from app.lab.shared import TAYLOR, design_key
from robots import TaylorAnalysis

if TYPE_CHECKING:
    from app.lab.session import Session

REAL = (70, 120, 220)  # omega < 0: real ellipse
IMAGINARY = (230, 120, 120)  # omega > 0: the point disappears
PREDICTED = (230, 120, 20)
EXACT = (20, 20, 20)
HANDLE = (230, 30, 30)
MAP_SAMPLES = 31


class TaylorPanel:
    @staticmethod
    def applies(robot: object) -> bool:
        return hasattr(robot, "taylor_stability") and bool(getattr(robot, "taylor_examples", None))

    def __init__(self, session: Session) -> None:
        self.s = session
        robot = session.robot
        if not isinstance(robot, TaylorAnalysis):
            raise TypeError(f"the {robot.kind} robot declares no TaylorAnalysis")
        self.robot: TaylorAnalysis[Any] = robot
        self.examples: dict[str, dict[str, Any]] = dict(robot.taylor_examples)
        first = next(iter(self.examples.values()))
        #: the three plots, made when the student opens them (the "All" view of a robot with
        #: many plots would otherwise shrink every plot below readability)
        self.sign: Any = None
        self.locus: Any = None
        self.image: Any = None
        gui = session.client.gui
        with session.tabs.add_tab("Taylor"):
            gui.add_markdown(
                "Second-order Taylor analysis (3.6.1) of an isolated singularity: does it "
                "disappear, or open into a bicuspid or a deltoid, and for which perturbations?"
            )
            self.example = gui.add_dropdown("Singular point", list(self.examples))
            self.p1 = gui.add_dropdown("Perturb p1", [first["perturb"][0]])
            self.p2 = gui.add_dropdown("Perturb p2", ["none"])
            self.span = gui.add_number("Span ±", float(first["span"][0]), step=1e-4)
            self.result = gui.add_markdown("")
            self.open = gui.add_button("Open the Taylor plots (sign map, locus)")
            self.live = gui.add_markdown("")
        self._lock = threading.Lock()
        self.dp = np.zeros(2)
        self.data: dict[str, Any] | None = None
        self._want_map = True
        # a job finishing after the tab closed writes nothing: its drawing is under the
        # session's guard (Worker.drawing), and a gone tab's error is not shown
        self.worker = session.add_worker(self._compute, lambda e: session.notify(f"Taylor: {e}"))
        self.example.on_update(lambda _e: self._choose_example())
        self.p1.on_update(lambda _e: self._redo())
        self.p2.on_update(lambda _e: self._redo())
        self.span.on_update(lambda _e: self._redo())
        self.open.on_click(lambda _e: self.open_plots())
        self._analysed_g = session.g  #: the geometry of the last requested analysis
        self._choose_example()
        session.on_change(self.update)

    def open_plots(self) -> None:
        """Make the sign map and the two locus plots and show them with the robot ("All")."""
        s = self.s
        if self.sign is None:
            self.sign = s.board(
                "taylor-sign",
                xrange=(-1.0, 1.0),
                yrange=(-1.0, 1.0),
                title="Taylor: sign of ω over the perturbation",
                xlabel="Δp1",
                ylabel="Δp2",
            )
            self.sign.key(
                [
                    ("ω < 0: closed curve (cusps)", REAL, "area"),
                    ("ω > 0: the point disappears", IMAGINARY, "area"),
                    ("perturbation (drag)", HANDLE, "dot"),
                ]
            )
            kw = {"xrange": (-1.0, 1.0), "yrange": (-1.0, 1.0)}
            self.locus = s.board(
                "taylor-locus", title="Perturbed locus near y0", xlabel="y1", ylabel="y2", **kw
            )
            self.image = s.board(
                "taylor-input", title="Its image: input plane", xlabel="x1", ylabel="x2", **kw
            )
            for b in (self.locus, self.image):
                b.key([("predicted ellipse (3.62)", PREDICTED, "line"), ("exact locus", EXACT, "line")])
            self.sign.draggable("dp", (0.0, 0.0), self._dragged)
            self.open.visible = False
            self._redo()
        set_value(s.view_dropdown, "All")

    # -- requests ----------------------------------------------------------------------

    def _names(self) -> list[str]:
        model = self.robot.taylor_model()
        return list(model.g_names)

    def _choose_example(self) -> None:
        ex = self.examples[self.example.value]
        names = self._names()
        self.p1.options = names
        set_value(self.p1, ex["perturb"][0])
        self.p2.options = ["none", *names]
        set_value(self.p2, ex["perturb"][1] if len(ex["perturb"]) > 1 else "none")
        set_value(self.span, float(ex["span"][0]))
        self._redo()

    def _perturb(self) -> list[str]:
        p1, p2 = str(self.p1.value), str(self.p2.value)
        return [p1] if p2 in ("none", p1) else [p1, p2]

    def _redo(self) -> None:
        with self._lock:
            self.dp = np.zeros(2)
            self._want_map = True
        self.worker.request()

    def _dragged(self, uv: np.ndarray) -> None:
        span = max(float(self.span.value), 1e-12)
        with self._lock:
            self.dp = np.clip(np.asarray(uv, dtype=float)[:2], -span, span)
            if len(self._perturb()) == 1:
                self.dp[1] = 0.0
        if self.sign is not None:
            self.sign.marker("dp", self.dp, HANDLE, radius=0.014)
        self.worker.request()

    def _body(self, dp: np.ndarray, with_map: bool) -> dict[str, Any]:
        ex = self.examples[self.example.value]
        perturb = self._perturb()
        span = max(float(self.span.value), 1e-12)
        body: dict[str, Any] = {
            "point": ex["point"],
            "perturb": perturb,
            "span": [span] * len(perturb),
            "samples": MAP_SAMPLES if with_map else 3,
            "perturbation": dp[: len(perturb)].tolist(),
        }
        if "parameters" in ex:
            body["parameters"] = ex["parameters"]
        return body

    def _compute(self) -> None:
        if not self.s.alive.open:
            return
        with self._lock:
            dp, want_map = self.dp.copy(), self._want_map
            self._want_map = False
        data = self._analyse(self._body(dp, want_map))
        if want_map or self.data is None:
            with self.worker.drawing():  # ends the job if the tab closed during the analysis
                self.data = data
                self._draw_map(data)
            if not np.any(dp) and "shape" in data:  # start at three times the probe, omega < 0
                probe = 3 * np.asarray(data["shape"]["perturbation"])
                with self._lock:
                    start = not np.any(self.dp)  # unless the student dragged meanwhile
                    if start:
                        self.dp[: len(probe)] = probe
                    dp = self.dp.copy()
                data = self._analyse(self._body(dp, False))
            with self.worker.drawing():
                self._place_handle()
        with self.worker.drawing():
            self._draw_perturbation(data, dp)

    def _analyse(self, body: dict[str, Any]) -> dict[str, Any]:
        """The analysis of ``body`` at the tab's geometry, shared by every tab (read-only)."""
        g = self.s.g
        key = design_key(self.s.robot.kind, g, body)
        return TAYLOR.get(key, lambda: self.robot.taylor_stability(g, body))

    # -- drawing -----------------------------------------------------------------------

    def _draw_map(self, d: dict[str, Any]) -> None:
        names = d["perturb"]
        span = float(self.span.value)
        self._describe(d)
        if self.sign is None:
            return
        self.sign.xlabel = f"Δ{names[0]}"
        self.sign.ylabel = f"Δ{names[1]}" if len(names) > 1 else "ω (sign)"
        self.sign.set_ranges((-span, span), (-span, span))
        if "sign_map" not in d:
            self.sign.hide("points/map")
            return
        self._sign_points(d, span)

    def _describe(self, d: dict[str, Any]) -> None:
        terms = " ".join(f"{t['coefficient']:+.6g} {t['monomial']}" for t in d["omega"]["terms"])
        lines = [f"**Status:** {d['status']} — {d['reason']}."]
        if d["applies"]:
            lines.append(f"ω = {terms}")
            lines.append(f"**Prediction:** {d['directions']['summary']}.")
            if "shape" in d:
                shape = d["shape"]
                lines.append(
                    f"Where ω < 0 the point opens into a **{shape['name']}** ({shape['cusps']} cusps)."
                )
        self.result.content = "\n\n".join(lines)

    def _sign_points(self, d: dict[str, Any], span: float) -> None:
        axes = [np.asarray(a) for a in d["sign_map"]["axes"]]
        w = np.asarray(d["sign_map"]["omega"])
        if len(axes) == 1:
            u = np.repeat(axes[0], MAP_SAMPLES)
            v = np.tile(np.linspace(-span, span, MAP_SAMPLES), len(axes[0]))
            sign = np.repeat(w, MAP_SAMPLES)
        else:
            U, V = np.meshgrid(axes[0], axes[1], indexing="ij")
            u, v, sign = U.ravel(), V.ravel(), w.ravel()
        colors = np.where((sign < 0)[:, None], np.array(REAL), np.array(IMAGINARY))
        self.sign.points(
            "map", np.stack([u, v], -1), colors, size=1.0 / MAP_SAMPLES, shape="square", below=True
        )

    def _fit(self, board: Any, curves: list[np.ndarray], centre: np.ndarray) -> None:
        pts = [c for c in curves if len(c)]
        half = max([float(np.abs(c - centre).max()) for c in pts] + [1e-6]) * 1.3
        board.set_ranges((centre[0] - half, centre[0] + half), (centre[1] - half, centre[1] + half))

    def _draw_perturbation(self, d: dict[str, Any], dp: np.ndarray) -> None:
        p = d.get("perturbation")
        if p is None or not d["applies"]:
            self.live.content = ""
            for b in (self.locus, self.image):
                if b is not None:
                    b.hide("curve/")
            return
        names = d["perturb"]
        dp_text = ", ".join(f"Δ{n} = {v:+.3g}" for n, v in zip(names, dp, strict=False))
        exact_text = {True: "a closed curve", False: "no curve (the point is gone)", None: "out of range"}[
            p["exact_loop"]
        ]
        kind = "real" if p["omega"] < 0 else "imaginary"
        self.live.content = (
            f"{dp_text}: ω = {p['omega']:+.4g} → predicted {kind} ellipse; "
            f"exact locus: {exact_text}, image with **{p['cusps']}** cusps."
        )
        if self.locus is None or self.image is None:
            return
        model = self.robot.taylor_model()
        y0 = np.array([d["point"][n] for n in model.y_names])
        x0 = np.array([d["input_point"][n] for n in model.x_names])
        self.locus.xlabel, self.locus.ylabel = model.y_names
        self.image.xlabel, self.image.ylabel = model.x_names
        for board, key, centre in ((self.locus, "output", y0), (self.image, "input", x0)):
            pred = np.asarray(p["predicted"][key]).reshape(-1, 2)
            exact = np.asarray(p["exact"][key]).reshape(-1, 2)
            self._fit(board, [pred, exact], centre)
            board.curves("predicted", [pred], PREDICTED, thickness=0.004)
            board.curves("exact", [exact], EXACT, thickness=0.004)
            board.marker("centre", centre, (120, 120, 130), radius=0.008)

    def _place_handle(self) -> None:
        if self.sign is None:
            return
        uv = self.dp if len(self._perturb()) > 1 else np.array([self.dp[0], 0.0])
        self.sign.move_draggable("dp", uv)
        self.sign.marker("dp", uv, HANDLE, radius=0.014)

    def update(self, changed: set[str]) -> None:
        if "geometry" in changed and self.s.g is not self._analysed_g:  # not the build's redraw
            self._analysed_g = self.s.g
            self._redo()

    def close(self) -> None:
        self.worker.close()
