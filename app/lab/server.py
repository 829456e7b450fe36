"""The viser lab server: one :class:`Session` per browser tab."""

from __future__ import annotations

import threading
from typing import Any

import viser

import robots
from app.lab.session import Session


class LabServer:
    """Owns the viser server and the per-client sessions (created in ``on_client_connect``).

    ``kind`` is the robot a new tab opens on (default: the first of ``robots.REGISTRY``).
    """

    def __init__(
        self, host: str = "127.0.0.1", port: int = 8080, *, settings: Any = None, kind: str | None = None
    ) -> None:
        if kind is not None and kind not in robots.REGISTRY:
            raise ValueError(f"kind: unknown robot {kind!r}; one of {', '.join(robots.REGISTRY)}")
        self.settings = settings
        self.kind = kind
        self.services: dict[str, Any] = {}
        self.server = viser.ViserServer(host=host, port=port, label="ParoLab", verbose=False)
        self.server.gui.configure_theme(
            control_width="medium",
            show_share_button=False,
            brand_color=(47, 111, 214),
        )
        self.server.gui.main_panel.dock_right()  # docked on desktops, a bottom sheet on phones
        self.sessions: dict[int, Session] = {}
        self._camera_set = False
        self._lock = threading.Lock()
        self.server.on_client_connect(self._connect)
        self.server.on_client_disconnect(self._disconnect)

    @property
    def port(self) -> int:
        return self.server.get_port()

    def _connect(self, client: viser.ClientHandle) -> None:
        session = Session(client, self.kind, app=self)
        with self._lock:
            first = not self.sessions and not self._camera_set
            self.sessions[client.client_id] = session
        if first:
            self._set_initial_camera(session)

    def _set_initial_camera(self, session: Session) -> None:
        """New tabs open on the default robot's view (the client ignores camera messages sent
        before it has initialised, so this goes through viser's initial camera)."""
        position, look_at, up = session.view_camera("Robot")  # type: ignore[misc]
        cam = self.server.initial_camera
        cam.up = up
        cam.look_at = tuple(look_at)
        cam.position = tuple(position)
        self._camera_set = True
        session._apply_view()

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            session = self.sessions.pop(client.client_id, None)
        if session is not None:
            for p in session.panels:
                p.close()

    def switch_robot(self, client: viser.ClientHandle, kind: str) -> None:
        old = self.sessions.get(client.client_id)
        if old is not None:
            old.close()
        session = Session(client, kind, app=self)
        with self._lock:
            self.sessions[client.client_id] = session
        session._apply_view()

    def stop(self) -> None:
        for s in list(self.sessions.values()):
            for p in s.panels:
                p.close()
        self.server.stop()
