"""The classroom: the teacher's view of the connected lab tabs, a design pushed to every
student and taken back, students keeping (forking) a pushed design, and a goal the server
checks in each tab.

:class:`Classroom` keeps one :class:`_Seat` per tab (by viser client id): the student's own
state while a design is pushed (restored on take-back unless the student forked), the id of
the design the tab shows, and the assembly modes the tab has displayed (labels selected while
real, reset when the geometry or the robot changes). The :class:`StudentControls` folder in
each tab says what the teacher shows and offers "Keep it as mine". Tabs change through
:meth:`LabServer.open_design` (a robot switch when the design's robot differs); the REST
router (:mod:`app.api.routers.classroom`) authenticates the teacher and calls in here.
"""

from __future__ import annotations

import dataclasses
import math
import threading
from typing import TYPE_CHECKING, Any, Protocol

import robots
from app.designs import DesignStore, validate_design
from app.lab.save_design import design_body
from kinematics import FieldError

if TYPE_CHECKING:
    from app.lab.server import LabServer
    from app.lab.session import Session

#: a goal asks for at most this many assembly modes (the Stewart platform has 40)
MAX_GOAL_MODES = 40


@dataclasses.dataclass(frozen=True)
class Goal:
    """Display ``modes`` distinct real assembly modes of robot ``kind`` (at ``geometry``,
    when given: the design's)."""

    text: str
    kind: str
    modes: int
    geometry: dict[str, Any] | None = None


@dataclasses.dataclass(frozen=True)
class Pushed:
    """The design the teacher shows to every student."""

    id: str
    title: str
    design: dict[str, Any]


@dataclasses.dataclass(frozen=True)
class StudentRow:
    """One connected tab as the teacher sees it."""

    id: int
    robot: str
    design: str | None
    mode: str
    assembly_mode: str
    pushed: bool
    forked: bool
    visited: int
    reached: bool


@dataclasses.dataclass
class _Seat:
    own: dict[str, Any] | None = None  #: the student's state while a design is pushed
    own_design: str | None = None
    forked: bool = False
    design: str | None = None  #: the design the tab shows (share link, pushed or forked)
    visited: set[int] = dataclasses.field(default_factory=set)
    controls: StudentControls | None = None


def goal_reached(goal: Goal, kind: str, geometry: dict[str, Any], visited: int) -> bool:
    """Whether a tab on robot ``kind`` at ``geometry`` that displayed ``visited`` distinct
    real assembly modes meets ``goal``."""
    if kind != goal.kind or visited < goal.modes:
        return False
    if goal.geometry is None:
        return True
    return all(_close(geometry.get(k), v) for k, v in goal.geometry.items())


def _close(a: Any, b: Any) -> bool:
    if isinstance(a, int | float) and isinstance(b, int | float):
        return math.isclose(float(a), float(b), rel_tol=1e-9, abs_tol=1e-12)
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return len(a) == len(b) and all(_close(x, y) for x, y in zip(a, b, strict=True))
    return bool(a == b)


def pushed_design(store: DesignStore, design_id: str) -> Pushed:
    """The saved design ``design_id`` as the teacher pushes it (DesignNotFound if none)."""
    rec = store.get(design_id)
    return Pushed(rec.id, str(rec.design["title"]), rec.design)


def make_goal(store: DesignStore, text: str, kind: str | None, modes: int, design_id: str | None) -> Goal:
    """The goal the teacher asks for: FieldError names a bad field, DesignNotFound an unknown
    design (whose robot and geometry the goal then takes)."""
    geometry = None
    if design_id is not None:
        design = store.get(design_id).design
        kind, geometry = str(design["kind"]), dict(design["geometry"])
    if kind is None or kind not in robots.REGISTRY:
        raise FieldError("kind", f"unknown robot {kind!r}; known: {sorted(robots.REGISTRY)}")
    if not 1 <= modes <= MAX_GOAL_MODES:
        raise FieldError("modes", f"must be between 1 and {MAX_GOAL_MODES}")
    text = " ".join(text.split()) or f"find {modes} real assembly modes of the {kind}"
    return Goal(text, kind, modes, geometry)


class TeacherView(Protocol):
    """What the teacher's routes need: the class of one lab server (:class:`Classroom`) or
    of several worker processes (:class:`app.lab.workers.ClassroomFront`)."""

    @property
    def pushed(self) -> Pushed | None: ...
    @property
    def goal(self) -> Goal | None: ...
    def roster(self) -> list[StudentRow]: ...
    def push(self, design_id: str) -> Pushed: ...
    def take_back(self) -> None: ...
    def set_goal(self, text: str, kind: str | None, modes: int, design_id: str | None = None) -> Goal: ...
    def clear_goal(self) -> None: ...


class Classroom:
    """The teacher's handle on one :class:`LabServer` (thread-safe)."""

    def __init__(self, lab: LabServer, store: DesignStore) -> None:
        self.lab = lab
        self.store = store
        self.pushed: Pushed | None = None
        self.goal: Goal | None = None
        self._seats: dict[int, _Seat] = {}
        self._lock = threading.RLock()
        lab.on_session.append(self.attach)
        lab.on_close.append(self._forget)
        lab.opening_design = self.opening_design

    # -- the tabs ------------------------------------------------------------------

    def attach(self, session: Session, design_id: str | None) -> None:
        """A tab's new session (connect or robot switch): track its modes, add its folder."""
        with self._lock:
            seat = self._seats.setdefault(session.client.client_id, _Seat())
            if design_id is not None:
                seat.design = design_id
            seat.visited = set()
            seat.controls = StudentControls(session, self)
        session.on_change(lambda changed: self._on_change(session, changed))
        self._refresh(session)

    def _forget(self, client_id: int) -> None:
        with self._lock:
            self._seats.pop(client_id, None)

    def _on_change(self, session: Session, changed: set[str]) -> None:
        """After each redraw (under the session's lock): record the displayed mode."""
        snap = session.solved
        if snap is None:
            return
        with self._lock:
            seat = self._seats.get(session.client.client_id)
            if seat is None:
                return
            if "geometry" in changed:
                seat.visited = set()
            label = min(session.selected, snap.fk.count - 1)
            if snap.fk.real[snap.order[label]]:
                seat.visited.add(label)
        self._refresh(session)

    def _refresh(self, session: Session) -> None:
        with self._lock:
            seat = self._seats.get(session.client.client_id)
            if seat is None or seat.controls is None:
                return
            text = self._student_text(session, seat)
            controls = seat.controls
            show_fork = self.pushed is not None and not seat.forked and seat.design == self.pushed.id
        controls.show(text, show_fork)

    def _student_text(self, session: Session, seat: _Seat) -> str:
        lines = []
        if self.pushed is not None and seat.design == self.pushed.id:
            kept = " (you kept a copy)" if seat.forked else ""
            lines.append(f"The teacher is showing **{_md(self.pushed.title)}**{kept}.")
        if self.goal is not None:
            done = goal_reached(
                self.goal, session.robot.kind, robots.geometry_to_dict(session.g), len(seat.visited)
            )
            mark = "reached" if done else f"{len(seat.visited)} of {self.goal.modes} modes found"
            lines.append(f"Goal: {_md(self.goal.text)} ({mark})")
        return "\n\n".join(lines)

    # -- the teacher's actions ---------------------------------------------------------

    def roster(self) -> list[StudentRow]:
        """Every connected tab: robot, design, mode, and whether it reached the goal."""
        rows = []
        for cid, s in sorted(self.lab.sessions.items()):
            with s.lock:
                snap = s.solved
                label = s.solution_label(min(s.selected, snap.fk.count - 1)) if snap is not None else ""
                kind, mode, geometry = s.robot.kind, s.mode, robots.geometry_to_dict(s.g)
            with self._lock:
                seat = self._seats.get(cid)
                if seat is None:
                    continue
                reached = self.goal is not None and goal_reached(self.goal, kind, geometry, len(seat.visited))
                pushed = self.pushed is not None and seat.design == self.pushed.id and not seat.forked
                rows.append(
                    StudentRow(
                        cid, kind, seat.design, mode, label, pushed, seat.forked, len(seat.visited), reached
                    )
                )
        return rows

    def push(self, design_id: str) -> Pushed:
        """Show design ``design_id`` in every tab (DesignNotFound if there is none); each
        student's own state is kept for :meth:`take_back`."""
        pushed = pushed_design(self.store, design_id)
        self.show(pushed)
        return pushed

    def show(self, pushed: Pushed) -> None:
        """Show ``pushed`` in every tab (and in every tab that connects until the take-back)."""
        with self._lock:
            self.pushed = pushed
        for cid, s in self.lab.sessions.items():
            with self._lock:
                seat = self._seats.get(cid)
                if seat is None:
                    continue
                keep = seat.own is None and not (seat.design == pushed.id and not seat.forked)
            if keep:
                own = validate_design(design_body(s, "own", False))
                with self._lock:
                    seat.own, seat.own_design = own, seat.design
            with self._lock:
                seat.forked = False
                seat.design = pushed.id
            self._open(s, pushed.design)

    def opening_design(self) -> tuple[str, dict[str, Any]] | None:
        """The design a tab that connects now opens on: the pushed one, if any."""
        with self._lock:
            pushed = self.pushed
        return None if pushed is None else (pushed.id, dict(pushed.design))

    def take_back(self) -> None:
        """End the push: tabs that did not fork return to the student's own state."""
        with self._lock:
            pushed, self.pushed = self.pushed, None
        if pushed is None:
            return
        for cid, s in self.lab.sessions.items():
            with self._lock:
                seat = self._seats.get(cid)
                if seat is None:
                    continue
                own, seat.own = seat.own, None
                restore = None if seat.forked else own
                if restore is not None:
                    seat.design = seat.own_design
            if restore is not None:
                self._open(s, restore)
            else:
                self._refresh(s)

    def fork(self, client_id: int) -> None:
        """The student keeps the pushed design as their own state."""
        with self._lock:
            seat = self._seats.get(client_id)
            if seat is None or self.pushed is None or seat.design != self.pushed.id:
                return
            seat.forked = True
            seat.own = None
        s = self.lab.sessions.get(client_id)
        if s is not None:
            self._refresh(s)

    def set_goal(self, text: str, kind: str | None, modes: int, design_id: str | None = None) -> Goal:
        """The class goal; FieldError names a bad field, DesignNotFound an unknown design."""
        goal = make_goal(self.store, text, kind, modes, design_id)
        self.apply_goal(goal)
        return goal

    def clear_goal(self) -> None:
        self.apply_goal(None)

    def apply_goal(self, goal: Goal | None) -> None:
        """Set (or, with None, clear) the goal every tab is checked against."""
        with self._lock:
            self.goal = goal
        for s in self.lab.sessions.values():
            self._refresh(s)

    def _open(self, s: Session, design: dict[str, Any]) -> None:
        opened = self.lab.open_design(s.client, design)
        if opened is not None:
            self._refresh(opened)


def _md(text: str) -> str:
    """``text`` safe inside markdown (no links, emphasis or HTML from a title)."""
    return "".join("\\" + c if c in "\\`*_{}[]()#+-.!<>|~" else c for c in text)


class StudentControls:
    """The tab's "Class" folder: what the teacher shows, the goal, and "Keep it as mine"."""

    def __init__(self, session: Session, classroom: Classroom) -> None:
        gui = session.client.gui
        self.folder = gui.add_folder("Class", order=-1.0, visible=False)
        with self.folder:
            self.text = gui.add_markdown("")
            self.fork = gui.add_button("Keep it as mine", visible=False)
        cid = session.client.client_id
        self.fork.on_click(lambda _e: classroom.fork(cid))

    def show(self, text: str, fork: bool) -> None:
        if self.text.content != text:
            self.text.content = text
        if self.fork.visible != fork:
            self.fork.visible = fork
        if self.folder.visible != bool(text):
            self.folder.visible = bool(text)
