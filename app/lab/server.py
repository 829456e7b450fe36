"""The viser lab server: one :class:`Session` per browser tab.

viser runs the connect and disconnect callbacks of a tab on its thread pool and GUI callbacks
(the robot dropdown that calls :meth:`LabServer.switch_robot`) on other threads, so the three
can overlap. Each tab therefore has a :class:`_Tab` whose lock serialises building, switching
and closing its session: a disconnect waits for a build in progress and then closes what was
built, and a build or switch that finds the tab closed builds nothing. The tab's record is
dropped once both its connect and its disconnect have run, in either order.

A build cannot be interrupted halfway: one that was in flight when the websocket closed
finishes writing into the dead connection (viser drops those messages with the connection),
and :meth:`LabServer._in_flight` marks those writes as expected. Whatever draws after the build
(panel threads) asks :meth:`LabServer.alive` first and stops drawing once the tab has gone.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import dataclasses
import gc
import threading
import weakref
from collections.abc import Callable
from contextlib import AbstractContextManager
from typing import Any

import viser

import robots
from app.lab import viser_hints
from app.lab.lighting import configure_lighting
from app.lab.origin import (
    guard_gui_updates,
    guard_malformed_frames,
    install_host_check,
    install_origin_check,
    trusted_names,
)
from app.lab.session import Session
from app.settings import Settings


@dataclasses.dataclass
class _Tab:
    lock: threading.Lock = dataclasses.field(default_factory=threading.Lock)
    session: Session | None = None
    connected: bool = False  #: the connect callback has run (whether or not the build worked)
    closed: bool = False  #: the disconnect callback has run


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
        _tune_malloc()  # before viser's threads start
        viser_hints.install()
        self.server = viser.ViserServer(host=host, port=port, label="ParoLab", verbose=False)
        #: client_id -> the peer address of its websocket (for the hardware token log)
        #: client_id -> the websocket's request path (``/design/<id>`` for a share link)
        self.paths: dict[int, str] = {}
        #: client_id -> the host name the tab reached the lab by (for share links)
        self.hosts: dict[int, str] = {}
        self.peers = install_origin_check(self.server, trusted_names(settings), self.paths, self.hosts)
        install_host_check(self.server, trusted_names(settings))
        guard_gui_updates(self.server._websock_server)
        guard_malformed_frames()
        self.server.gui.configure_theme(
            control_width="medium",
            show_share_button=False,
            brand_color=(47, 111, 214),
        )
        configure_lighting(self.server.scene, (settings or Settings()).lab_lighting)
        self.server.gui.main_panel.dock_right()  # docked on desktops, a bottom sheet on phones
        self._tabs: dict[int, _Tab] = {}
        #: called with each new session and the design id it opened (connect, robot switch)
        self.on_session: list[Callable[[Session, str | None], None]] = []
        #: called with the client id of each tab that has gone
        self.on_close: list[Callable[[int], None]] = []
        #: the (id, design) a tab without a share link opens on (the classroom's pushed one)
        self.opening_design: Callable[[], tuple[str, dict[str, Any]] | None] | None = None
        self._camera_set = False
        self._lock = threading.Lock()  # guards _tabs and _camera_set
        self._reclaim = Reclaimer()
        _SERVERS.add(self)
        self.server.on_client_connect(self._connect)
        self.server.on_client_disconnect(self._disconnect)

    @property
    def port(self) -> int:
        return self.server.get_port()

    @property
    def sessions(self) -> dict[int, Session]:
        """The live sessions by client id (a snapshot)."""
        with self._lock:
            return {cid: t.session for cid, t in self._tabs.items() if t.session is not None}

    def alive(self, client: viser.ClientHandle) -> bool:
        """False once the tab's websocket has closed (panels stop drawing then)."""
        with self._lock:
            tab = self._tabs.get(client.client_id)
        if tab is None or tab.closed:
            return False
        return not client._websock_connection.get_message_buffer().done

    def peer(self, client: viser.ClientHandle) -> str:
        """The tab's network address, ``host:port`` (``"unknown"`` if not recorded)."""
        return self.peers.get(client.client_id, "unknown")

    def host_of(self, client: viser.ClientHandle) -> str:
        """The host name the tab's browser reached the lab by (``127.0.0.1`` if unknown)."""
        return self.hosts.get(client.client_id, "127.0.0.1")

    def _tab(self, client_id: int) -> _Tab:
        with self._lock:
            return self._tabs.setdefault(client_id, _Tab())

    def _forget(self, client_id: int) -> None:
        with self._lock:
            self._tabs.pop(client_id, None)
        self.peers.pop(client_id, None)
        self.hosts.pop(client_id, None)

    def _connect(self, client: viser.ClientHandle) -> None:
        guard_gui_updates(client._websock_connection)
        tab = self._tab(client.client_id)
        with tab.lock:
            try:
                if tab.closed or client.client_id not in self.peers:
                    return  # gone already, or refused by the Origin check (its early messages
                    # are still delivered after the close, the camera one included)
                with self._in_flight(client):
                    design_id, design = self._shared_design(client)
                    if design is None and self.opening_design is not None:
                        design_id, design = self.opening_design() or (None, None)
                    kind = design["kind"] if design else self.kind
                    tab.session = Session(client, kind, app=self)
                    with self._lock:
                        first = not self._camera_set
                        self._camera_set = True
                    if first:
                        self._set_initial_camera(tab.session)
                    else:  # the server's initial camera framed another tab's robot
                        tab.session._apply_view()
                    if design:
                        tab.session.load_design(design)
                    self._built(tab.session, design_id if design else None)
            finally:
                tab.connected = True
                if tab.closed:
                    self._forget(client.client_id)

    def _built(self, session: Session, design_id: str | None) -> None:
        for hook in self.on_session:
            hook(session, design_id)

    def _shared_design(self, client: viser.ClientHandle) -> tuple[str | None, dict[str, Any] | None]:
        """The id and saved design a share link opened this tab with (None for a plain tab, or
        when the design is gone or no store is configured: the tab then opens as usual)."""
        from app.designs import DesignNotFound, design_id_from_ws_path

        design_id = design_id_from_ws_path(self.paths.pop(client.client_id, ""))
        store = self.services.get("designs")
        if design_id is None or store is None:
            return None, None
        try:
            return design_id, dict(store.get(design_id).design)
        except DesignNotFound:
            client.add_notification("ParoLab", f"No saved design {design_id!r}.", auto_close_seconds=8.0)
            return None, None

    @staticmethod
    def _in_flight(client: viser.ClientHandle) -> AbstractContextManager[None]:
        """A build, switch or first view whose writes may land after the tab closed (the
        disconnect, waiting on the tab's lock, closes the session right after)."""
        return client._websock_connection.get_message_buffer().sanctioned_dead_writes()

    def _set_initial_camera(self, session: Session) -> None:
        """New tabs open on the default robot's view (the client ignores camera messages sent
        before it has initialised, so this goes through viser's initial camera)."""
        view = session.view_camera("Robot")
        assert view is not None  # "Robot" is every session's first view
        position, look_at, up = view
        cam = self.server.initial_camera
        cam.up = up
        cam.look_at = tuple(look_at)
        cam.position = tuple(position)
        session._apply_view()

    def _disconnect(self, client: viser.ClientHandle) -> None:
        tab = self._tab(client.client_id)
        with tab.lock:
            tab.closed = True
            session, tab.session = tab.session, None
            if session is not None:
                _close_panels(session)
            if tab.connected:
                self._forget(client.client_id)
        for hook in self.on_close:
            hook(client.client_id)
        if session is not None:
            self._reclaim.soon()

    def switch_robot(self, client: viser.ClientHandle, kind: str) -> None:
        """Replace the tab's session by one of robot ``kind`` (nothing if the tab has gone)."""
        with self._lock:
            tab = self._tabs.get(client.client_id)
        if tab is None:
            return
        with tab.lock:
            if tab.closed or tab.session is None:
                return
            self._switch_locked(tab, client, kind)

    def _switch_locked(self, tab: _Tab, client: viser.ClientHandle, kind: str) -> None:
        assert tab.session is not None
        old, tab.session = tab.session, None
        with self._in_flight(client):
            old.close()
            if self.alive(client):
                tab.session = Session(client, kind, app=self)
                tab.session._apply_view()
                self._built(tab.session, None)

    def open_design(self, client: viser.ClientHandle, design: dict[str, Any]) -> Session | None:
        """Show a saved design in the tab (switching robot when it differs); returns the tab's
        session, or None when the tab has gone."""
        with self._lock:
            tab = self._tabs.get(client.client_id)
        if tab is None:
            return None
        with tab.lock:
            if tab.closed or tab.session is None:
                return None
            if tab.session.robot.kind != design["kind"]:
                self._switch_locked(tab, client, str(design["kind"]))
            session = tab.session
            if session is None:
                return None
            with self._in_flight(client):
                session.load_design(design)
            return session

    def stop(self) -> None:
        with self._lock:
            tabs = list(self._tabs.values())
        for tab in tabs:
            with tab.lock:
                tab.closed = True
                session, tab.session = tab.session, None
            if session is not None:
                _close_panels(session)
        self._reclaim.cancel()
        self.server.stop()


def _close_panels(session: Session) -> None:
    """Stop a session's panels and FK refresh (their threads) without touching the gone
    client's GUI."""
    session.stop_background()


def _libc() -> Any:
    global _LIBC
    if _LIBC is None:
        try:
            _LIBC = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        except OSError:
            _LIBC = False
    return _LIBC


#: glibc ``mallopt`` parameters: the number of malloc arenas, the size from which blocks are mmapped
_M_ARENA_MAX, _M_MMAP_THRESHOLD = -8, -3
#: blocks of this size and above (numpy arrays of a few thousand points) get their own mapping
MMAP_THRESHOLD_BYTES = 256 * 1024


def _tune_malloc() -> None:
    """Let the memory of closed tabs go back to the system: glibc gives each of viser's pool
    threads a malloc arena of its own, and after a large block is freed raises the size from
    which blocks are mmapped, so a class's arrays end up spread over arenas that stay at
    their peak (a 20-tab class left 365 -> 475 MB after closing; 380 -> 354 MB with 2 arenas
    and a fixed 256 kB mmap threshold). Elsewhere than glibc nothing is done."""
    mallopt = getattr(_libc(), "mallopt", None)
    if mallopt is not None:
        mallopt(_M_ARENA_MAX, 2)
        mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)


def _return_freed_memory() -> None:
    """Hand the memory a closed session freed back to the system: glibc keeps freed blocks
    in the arenas of viser's pool threads, so without ``malloc_trim`` the server's RSS stays
    at its peak after a class leaves. Elsewhere than glibc nothing is done."""
    trim = getattr(_libc(), "malloc_trim", None)
    if trim is not None:
        trim(0)


_LIBC: Any = None

#: seconds after the last tab closed before a closed class's memory is reclaimed
RECLAIM_DELAY_S = 1.0

#: the lab servers of this process (the reclaimer collects only when none has a live tab)
_SERVERS: weakref.WeakSet[LabServer] = weakref.WeakSet()


def _live_tabs() -> int:
    """Tabs with a session (or being built) on every lab server of this process."""
    total = 0
    for lab in list(_SERVERS):
        with lab._lock:
            total += sum(1 for t in lab._tabs.values() if not t.closed)
    return total


class Reclaimer:
    """Return the memory of closed sessions to the system once a class has left.

    A closed session is held in reference cycles (its widgets' callbacks refer to it) until
    Python's cyclic collector runs, so a ``malloc_trim`` right after the close found most of
    it still in use: 30 closed tabs left 278 -> 308 MB (+11 %), and ``gc.collect()`` then
    ``malloc_trim`` gave 296 MB (+6.5 %; /tmp harness, one process).

    A full collection walks every object of the process under the GIL (tens of ms in a lab
    process, more in a large test process), which stalls the tabs still open (it held up a
    hardware lease's 0.5 s answers). So it runs only once no tab of any lab server in the
    process is open, :data:`RECLAIM_DELAY_S` after the last close; a student leaving a class
    in progress leaves the sessions to Python's own collections. After it, everything still
    alive (modules, compiled kernels, caches: the start-up) is frozen (``gc.freeze``) so that
    the automatic full collections during the next class walk only that class's objects;
    the next reclaim unfreezes it first, so nothing frozen outlives its last reference."""

    def __init__(self, delay_s: float = RECLAIM_DELAY_S, live: Callable[[], int] = _live_tabs) -> None:
        self.delay_s = delay_s
        self.live = live
        self.runs = 0  #: collections made (tests read it)
        self.skipped = 0  #: reclaims not made because a tab was open (tests read it)
        self._mu = threading.Lock()
        self._timer: threading.Timer | None = None

    def soon(self) -> None:
        """Reclaim :attr:`delay_s` after the latest call (earlier pending calls are merged)."""
        with self._mu:
            if self._timer is not None:
                self._timer.cancel()
            self._timer = threading.Timer(self.delay_s, self._run)
            self._timer.daemon = True
            self._timer.start()

    def cancel(self) -> None:
        with self._mu:
            if self._timer is not None:
                self._timer.cancel()
                self._timer = None

    def _run(self) -> None:
        with self._mu:
            self._timer = None
        if self.live() > 0:
            self.skipped += 1
            return
        gc.unfreeze()
        gc.collect()
        _return_freed_memory()
        gc.freeze()
        self.runs += 1
