"""A bare viser client over a raw websocket, standing in for a browser tab in tests that need
dozens of tabs (or a tab that freezes on cue): it sends the camera message that makes viser
call ``on_client_connect``, decodes the server's message batches, can change a GUI value, and
answers localStorage reads (the lab's liveness round trip) until told to freeze."""

from __future__ import annotations

import threading
from typing import Any

import msgspec
import viser
import zstandard
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import ClientConnection, connect

CAMERA = {
    "type": "ViewerCameraMessage",
    "wxyz": (1.0, 0.0, 0.0, 0.0),
    "position": (3.0, -3.0, 2.0),
    "fov": 0.9,
    "near": 0.01,
    "far": 1000.0,
    "image_height": 900,
    "image_width": 1280,
    "look_at": (0.0, 0.0, 0.0),
    "up_direction": (0.0, 0.0, 1.0),
}


def decode_batch(data: bytes) -> list[dict[str, Any]]:
    """The messages of one server frame (viser's zstd-compressed msgpack layout)."""
    inner_len = int.from_bytes(data[0:8], "little")
    compressed_len = int.from_bytes(data[8:16], "little")
    inner = zstandard.ZstdDecompressor().decompress(data[16 : 16 + compressed_len], max_output_size=inner_len)
    return list(msgspec.msgpack.decode(inner)["messages"])


class RawTab:
    """One tab: ``RawTab(port)`` connects and reports its camera; ``close()`` leaves."""

    def __init__(
        self, port: int, *, origin: str | None = None, host: str = "127.0.0.1", path: str = ""
    ) -> None:
        headers = {"Origin": origin} if origin else None
        self.ws: ClientConnection = connect(
            f"ws://{host}:{port}{path}",
            subprotocols=[f"viser-v{viser.__version__}"],  # type: ignore[list-item]
            additional_headers=headers,
            max_size=None,
            open_timeout=30,
        )
        self.answer_storage = True  #: False = frozen: localStorage reads go unanswered
        self.storage_reads = 0
        self.close_code: int | None = None
        self.dropdowns: dict[str, str] = {}  #: label -> uuid of the GUI dropdowns seen
        self.numbers: dict[str, str] = {}  #: label -> uuid of the number inputs and sliders seen
        self.widgets: dict[str, str] = {}  #: label -> uuid of every GUI input seen
        self.values: dict[str, Any] = {}  #: label -> the latest value the server sent
        self._labels: dict[str, str] = {}  #: uuid -> label
        self.lighting: list[dict[str, Any]] = []  #: the environment-map and light messages seen
        self._seen = threading.Condition()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        try:
            self.send(CAMERA)
        except ConnectionClosed:
            self._reader.join(timeout=10)  # refused at connect: close_code says why

    def send(self, message: dict[str, Any]) -> None:
        self.ws.send(msgspec.msgpack.encode(message))

    def set_gui_value(self, uuid: str, value: Any) -> None:
        self.send({"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"value": value}})

    def wait_dropdown(self, label: str, timeout: float = 30.0) -> str | None:
        with self._seen:
            self._seen.wait_for(lambda: label in self.dropdowns or self.close_code is not None, timeout)
            return self.dropdowns.get(label)

    def _read(self) -> None:
        try:
            while True:
                data = self.ws.recv()
                if not isinstance(data, bytes):
                    continue
                for m in decode_batch(data):
                    self._handle(m)
        except (ConnectionClosed, OSError):
            pass
        finally:
            with self._seen:
                self.close_code = self.ws.close_code if self.ws.close_code is not None else -1
                self._seen.notify_all()

    def wait_value(self, label: str, predicate: Any, timeout: float = 30.0) -> bool:
        """Wait until the widget ``label`` has a value that satisfies ``predicate``."""
        with self._seen:
            return self._seen.wait_for(
                lambda: label in self.values and predicate(self.values[label]), timeout
            )

    def _handle(self, m: dict[str, Any]) -> None:
        kind = str(m.get("type"))
        if kind == "EnvironmentMapMessage" or kind.endswith("LightMessage"):
            with self._seen:
                self.lighting.append(m)
                self._seen.notify_all()
        if kind.startswith("Gui") and "label" in m.get("props", {}) and "value" in m:
            with self._seen:
                label = m["props"]["label"]
                self.widgets[label], self._labels[m["uuid"]] = m["uuid"], label
                self.values[label] = m["value"]
                self._seen.notify_all()
        if kind == "GuiUpdateMessage" and "value" in m.get("updates", {}) and m["uuid"] in self._labels:
            with self._seen:
                self.values[self._labels[m["uuid"]]] = m["updates"]["value"]
                self._seen.notify_all()
        if kind == "GuiDropdownMessage":
            with self._seen:
                self.dropdowns[m["props"]["label"]] = m["uuid"]
                self._seen.notify_all()
        elif kind in ("GuiNumberMessage", "GuiSliderMessage"):
            with self._seen:
                self.numbers[m["props"]["label"]] = m["uuid"]
                self._seen.notify_all()
        elif kind == "LocalStorageGetItemRequestMessage" and self.answer_storage:
            self.storage_reads += 1
            self.send(
                {
                    "type": "LocalStorageGetItemResponseMessage",
                    "value": None,
                    "error": None,
                    "request_uuid": m["request_uuid"],
                }
            )

    def close(self) -> None:
        self.ws.close()
        self._reader.join(timeout=10)


def raw_tab_on(lab: Any, kind: str) -> tuple[RawTab, Any]:
    """A raw tab on ``lab`` (the only one), switched to robot ``kind``, and its session."""
    from conftest import wait_for

    tab = RawTab(lab.port)
    assert wait_for(lambda: len(lab.sessions) == 1, 60)
    (cid,) = lab.sessions
    lab.switch_robot(lab.sessions[cid].client, kind)
    assert wait_for(lambda: cid in lab.sessions and lab.sessions[cid].robot.kind == kind, 60)
    return tab, lab.sessions[cid]
