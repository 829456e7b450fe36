"""The lab's "Save design" controls: a title, a public checkbox and a button that stores the
tab's current state through :mod:`app.designs` and shows the share link and the edit key.

:func:`design_body` reads the state (robot, geometry, joints, the chosen assembly and working
modes, the camera) under the session's lock; the store validates it with the same checks as
``POST /api/v1/designs``. The share link is ``/d/<id>`` on the REST port of the host the tab
reached the lab by (it redirects to the lab), or the lab's own ``?websocket=`` link when the
lab runs without the REST server's settings.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import viser
from sqlalchemy.exc import SQLAlchemyError

import robots
from app.designs import DesignBody, StoreFull, View, lab_share_url, validate_design
from kinematics import FieldError

if TYPE_CHECKING:
    from app.designs import DesignStore
    from app.lab.session import Session


_DB_DOWN = "Not saved: the design database is unavailable; try again."


@dataclass(frozen=True)
class SavedDesign:
    """A design the student saved: its id, the link that reopens it and the edit key."""

    id: str
    link: str
    edit_key: str


def design_body(session: Session, title: str, public: bool) -> DesignBody:
    """The session's current state as a design (``assembly_mode`` indexes the FK solutions
    in the order ``robot.fk`` lists them, as the REST API does)."""
    with session.lock:
        snap = session.solved
        assert snap is not None
        mode = int(snap.order[min(session.selected, snap.fk.count - 1)])
        robot = session.robot
        body = {
            "title": title,
            "kind": robot.kind,
            "geometry": robots.geometry_to_dict(snap.g),
            "joints": robot.joints_dict(snap.q),
            "assembly_mode": mode,
            "working_mode": session.working_mode,
            "public": public,
        }
    return DesignBody.model_validate({**body, "view": _camera_view(session)})


def _camera_view(session: Session) -> View | None:
    try:
        cam = session.client.camera
        return View(
            position=tuple(float(v) for v in cam.position),  # type: ignore[arg-type]
            look_at=tuple(float(v) for v in cam.look_at),  # type: ignore[arg-type]
            up=tuple(float(v) for v in cam.up_direction),  # type: ignore[arg-type]
        )
    except (AttributeError, AssertionError, TypeError, ValueError):  # no camera reported yet
        return None


def share_link(session: Session, design_id: str) -> str:
    """Where classmates open the design: ``/d/<id>`` on the REST port, same host."""
    app = session.app
    host = getattr(app, "host_of", lambda _c: "127.0.0.1")(session.client)
    settings = getattr(app, "settings", None)
    if settings is None:
        port = app.port if app is not None else 8080
        return lab_share_url(f"http://{host}:{port}", design_id)
    return f"http://{host}:{settings.port}/d/{design_id}"


class SaveDesignControls:
    """The folder "Save design" in the tab's Robot controls."""

    def __init__(self, session: Session) -> None:
        self.session = session
        gui = session.client.gui
        with gui.add_folder("Save design", expand_by_default=False):
            self.title = gui.add_text("Title", f"My {session.robot.kind}")
            self.public = gui.add_checkbox("Public (listed on the home page)", False)
            self.button = gui.add_button("Save design", icon=viser.Icon.DEVICE_FLOPPY)
            self.result = gui.add_markdown("")
        self.button.on_click(self._on_save)
        self.last: SavedDesign | None = None

    def _on_save(self, _e: object) -> None:
        self.save()

    def save(self) -> SavedDesign | None:
        """Store the tab's state; shows the link and key, or why it was not saved."""
        app = self.session.app
        store: DesignStore | None = getattr(app, "services", {}).get("designs")
        if store is None:
            self.result.content = "Saving needs the design database; this lab runs without one."
            return None
        try:
            body = design_body(self.session, str(self.title.value), bool(self.public.value))
            rec, key = store.create(validate_design(body))
        except FieldError as exc:
            self.result.content = f"Not saved: {robots.field_message(exc)}"
            return None
        except ValueError as exc:  # pydantic: e.g. a blank or over-long title
            errors = getattr(exc, "errors", None)
            msg = errors()[0]["msg"] if callable(errors) else str(exc)
            self.result.content = f"Not saved: {msg}"
            return None
        except (StoreFull, SQLAlchemyError) as exc:  # full or down: say so, keep the tab alive
            self.result.content = f"Not saved: {exc}" if isinstance(exc, StoreFull) else _DB_DOWN
            return None
        link = share_link(self.session, rec.id)
        self.last = SavedDesign(rec.id, link, key)
        self.result.content = (
            f"Saved as **{rec.id}**. Share link: [{link}]({link})\n\n"
            f"Edit key (shown once; keep it to update or delete the design): `{key}`"
        )
        return self.last
