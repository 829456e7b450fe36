"""``/classroom`` and ``/teacher``: the teacher's view of the lab tabs connected to this
server (started with ``--teacher-token``).

Every ``/api/v1/classroom`` route needs ``Authorization: Bearer <PAROLAB_TEACHER_TOKEN>``:
compared in constant time, never logged, 401 otherwise and 429 after repeated wrong tokens
from one address (:class:`app.hardware.auth.ControlGate`). A browser request whose
``Origin`` is not this server's own host:port is refused with 403, and the trusted-hosts
middleware refuses unknown ``Host`` names (400). Without a token the routes answer 404.
``GET /teacher`` is the page; it asks for the token and keeps it in the tab's session
storage, never in a URL.
"""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Depends, FastAPI, Header, HTTPException, Request, Response
from fastapi.responses import FileResponse
from pydantic import BaseModel, ConfigDict, Field

from app.designs import DesignNotFound
from app.hardware.auth import ControlGate, ReadOnly, Throttled, WrongToken
from app.lab.classroom import MAX_GOAL_MODES, TeacherView
from app.lab.origin import origin_allowed, trusted_names
from app.settings import Settings

router = APIRouter(prefix="/classroom", tags=["classroom"])
page_router = APIRouter(tags=["classroom"])


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid")


class StudentOut(BaseModel):
    id: int = Field(description="the tab's client id")
    robot: str
    design: str | None = Field(description="id of the saved design the tab shows, if any")
    mode: str = Field(description="FK or IK")
    assembly_mode: str = Field(description="the displayed assembly mode, e.g. σ2 (real)")
    pushed: bool = Field(description="the tab shows the teacher's pushed design")
    forked: bool = Field(description="the student kept the pushed design as their own")
    visited: int = Field(description="distinct real assembly modes displayed at this geometry")
    reached: bool = Field(description="the tab meets the goal")


class GoalIn(_Model):
    text: str = Field("", max_length=200, description="the goal in words, shown to the students")
    kind: str | None = Field(None, max_length=32, description="robot kind (or give design)")
    modes: int = Field(..., ge=1, le=MAX_GOAL_MODES, description="distinct real assembly modes to display")
    design: str | None = Field(None, max_length=16, description="a saved design: its robot and geometry")


class GoalOut(BaseModel):
    text: str
    kind: str
    modes: int
    geometry: dict[str, Any] | None


class PushIn(_Model):
    design: str = Field(..., min_length=1, max_length=16, description="id of a saved design")


class PushedOut(BaseModel):
    id: str
    title: str


class ClassroomOut(BaseModel):
    students: list[StudentOut]
    pushed: PushedOut | None
    goal: GoalOut | None


def _teacher(
    request: Request,
    authorization: Annotated[str | None, Header(description="Bearer <teacher token>")] = None,
) -> TeacherView:
    settings: Settings = request.app.state.settings
    gate: ControlGate = request.app.state.teacher_gate
    if not origin_allowed(
        request.headers.get("origin"), request.headers.get("host"), trusted_names(settings)
    ):
        raise HTTPException(403, "cross-origin request refused")
    given = None
    if authorization and authorization[:7].lower() == "bearer ":
        given = authorization[7:].strip()
    address = request.client.host if request.client else "unknown"
    try:
        gate.authorize(given, address)
    except ReadOnly:
        raise HTTPException(404, "the teacher view is off: start the server with --teacher-token") from None
    except Throttled as exc:
        raise HTTPException(429, str(exc), headers={"Retry-After": f"{exc.retry_after:.0f}"}) from None
    except WrongToken:
        raise HTTPException(
            401, "missing or wrong teacher token", headers={"WWW-Authenticate": "Bearer"}
        ) from None
    classroom: TeacherView | None = getattr(request.app.state, "classroom", None)
    if classroom is None:
        raise HTTPException(503, "no lab runs in this server process")
    return classroom


TeacherDep = Annotated[TeacherView, Depends(_teacher)]


def _out(c: TeacherView) -> ClassroomOut:
    goal = c.goal
    pushed = c.pushed
    return ClassroomOut(
        students=[StudentOut(**vars(r)) for r in c.roster()],
        pushed=None if pushed is None else PushedOut(id=pushed.id, title=pushed.title),
        goal=None if goal is None else GoalOut(**vars(goal)),
    )


@router.get("", response_model=ClassroomOut)
def classroom(c: TeacherDep) -> ClassroomOut:
    """The connected tabs (robot, design, mode, goal progress), the pushed design and the goal."""
    return _out(c)


@router.post("/push", response_model=ClassroomOut)
def push(c: TeacherDep, body: PushIn) -> ClassroomOut:
    """Show a saved design in every student's tab (their own state is kept)."""
    try:
        c.push(body.design)
    except DesignNotFound:
        raise HTTPException(404, f"no design {body.design!r}") from None
    return _out(c)


@router.delete("/push", response_model=ClassroomOut)
def take_back(c: TeacherDep) -> ClassroomOut:
    """End the push: every tab that did not keep the design returns to its own state."""
    c.take_back()
    return _out(c)


@router.put("/goal", response_model=ClassroomOut)
def set_goal(c: TeacherDep, body: GoalIn) -> ClassroomOut:
    """Set the class goal: display ``modes`` distinct real assembly modes of a robot (at a
    saved design's geometry when ``design`` is given)."""
    try:
        c.set_goal(body.text, body.kind, body.modes, body.design)
    except DesignNotFound:
        raise HTTPException(404, f"no design {body.design!r}") from None
    return _out(c)


@router.delete("/goal", response_model=ClassroomOut)
def clear_goal(c: TeacherDep) -> ClassroomOut:
    c.clear_goal()
    return _out(c)


@page_router.get("/teacher", include_in_schema=False, response_model=None)
def teacher_page(request: Request) -> Response:
    from app.api import STATIC_DIR

    return FileResponse(STATIC_DIR / "teacher.html", headers={"Cache-Control": "no-store"})


def install(api: FastAPI, settings: Settings) -> None:
    api.state.teacher_gate = ControlGate(
        settings.teacher_token, what="teacher", setting="PAROLAB_TEACHER_TOKEN (--teacher-token)"
    )
    api.include_router(router, prefix="/api/v1")
    api.include_router(page_router)
