"""Hardware control cannot be bypassed: token policy, the shared token gate (logged and
throttled), the open protective stop, PID bounds, trusted hosts, and the Dask cluster's TLS.
The emulator (``python -m app.hardware.emulator``, on a real pty) stands in for the robot."""

from __future__ import annotations

import logging
import socket
import subprocess
import sys

import pytest
from _emulator import ROOT, TOKEN, start_emulator, stop_emulator
from conftest import wait_for
from fastapi.testclient import TestClient
from pydantic import ValidationError

from app.api import create_app
from app.hardware.auth import MAX_FAILURES, MIN_TOKEN_CHARS, ControlGate, ReadOnly, Throttled, WrongToken
from app.hardware.driver import HardwareLink
from app.hardware.profile import GAIN_BOUNDS, check_gains
from app.settings import Settings
from kinematics import FieldError

AUTH = {"Authorization": f"Bearer {TOKEN}"}


@pytest.fixture(scope="module")
def emulator(tmp_path_factory):
    link = tmp_path_factory.mktemp("emu") / "robot"
    proc = start_emulator(link)
    yield link
    stop_emulator(proc)


@pytest.fixture
def server(emulator):
    app = create_app(Settings(hardware=[f"arm={emulator}"], hardware_token=TOKEN))
    with TestClient(app) as client:
        assert wait_for(lambda: client.get("/api/v1/hardware/arm/state").json()["connected"], 10)
        yield client
    app.state.hardware.close()


def lease(client: TestClient) -> dict[str, str]:
    r = client.post("/api/v1/hardware/arm/lease", headers=AUTH)
    assert r.status_code == 200, r.text
    return {**AUTH, "X-Parolab-Lease": r.json()["lease"]}


# ----------------------------------------------------------------------------- token policy


@pytest.mark.parametrize("token", ["", " ", "x" * (MIN_TOKEN_CHARS - 1), " " * 20 + "abc"])
def test_empty_or_short_token_is_refused(token):
    with pytest.raises(ValidationError, match="at least 16"):
        Settings(hardware_token=token)
    with pytest.raises(ValueError, match="at least 16"):
        ControlGate(token)


def test_unset_token_is_read_only_and_long_one_accepted():
    assert Settings().hardware_token is None and ControlGate(None).read_only
    assert Settings(hardware_token="y" * MIN_TOKEN_CHARS).hardware_token == "y" * MIN_TOKEN_CHARS
    with pytest.raises(ReadOnly):
        ControlGate(None).authorize("anything", "1.2.3.4")


def test_server_refuses_to_start_with_an_empty_token():
    env = {"PAROLAB_HARDWARE_TOKEN": "", "PATH": "/usr/bin:/bin", "PYTHONPATH": str(ROOT)}
    r = subprocess.run(
        [sys.executable, "-m", "app", "--port", "0", "--lab-port", "0"],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert "PAROLAB_HARDWARE_TOKEN is 0 characters" in r.stderr and "at least 16" in r.stderr
    assert "ParoLab lab" not in r.stdout  # nothing was served


def test_empty_bearer_never_gets_a_lease(server):
    for headers in ({"Authorization": "Bearer "}, {"Authorization": "Bearer"}, {}):
        assert server.post("/api/v1/hardware/arm/lease", headers=headers).status_code == 401
    assert server.get("/api/v1/hardware/arm/state").json()["lease"]["held"] is False


# ----------------------------------------------------------------------------- gate


def test_wrong_tokens_are_logged_with_the_address_and_throttled(caplog):
    now = [0.0]
    gate = ControlGate(TOKEN, window_s=60.0, clock=lambda: now[0])
    caplog.set_level(logging.WARNING, logger="parolab.hardware.auth")
    secret_guess = "guess-0123456789abcdef"
    for _ in range(MAX_FAILURES):
        with pytest.raises(WrongToken):
            gate.authorize(secret_guess, "10.0.0.7")
    assert gate.failures("10.0.0.7") == MAX_FAILURES
    # throttled: even the right token is refused until the window has passed
    with pytest.raises(Throttled) as exc:
        gate.authorize(TOKEN, "10.0.0.7")
    assert 59.0 <= exc.value.retry_after <= 60.0
    gate.authorize(TOKEN, "10.0.0.8")  # another address is not affected
    text = caplog.text
    assert text.count("10.0.0.7") == MAX_FAILURES + 1  # each failure, and the throttling once
    assert secret_guess not in text and TOKEN not in text
    for _ in range(50):  # a flood while throttled is logged once per window, not per attempt
        with pytest.raises(Throttled):
            gate.authorize(secret_guess, "10.0.0.7")
    assert caplog.text.count("10.0.0.7") == MAX_FAILURES + 1
    now[0] = 61.0
    gate.authorize(TOKEN, "10.0.0.7")
    assert gate.failures("10.0.0.7") == 0


def test_rest_throttles_repeated_wrong_tokens_with_429(server, caplog):
    caplog.set_level(logging.WARNING, logger="parolab.hardware.auth")
    bad = {"Authorization": "Bearer not-the-token-at-all"}
    codes = [server.post("/api/v1/hardware/arm/lease", headers=bad).status_code for _ in range(MAX_FAILURES)]
    assert codes == [401] * MAX_FAILURES
    r = server.post("/api/v1/hardware/arm/lease", headers=AUTH)
    assert r.status_code == 429 and int(r.headers["Retry-After"]) >= 1
    assert "testclient" in caplog.text and "not-the-token-at-all" not in caplog.text


def test_non_ascii_token_is_a_401_not_a_500(server):
    r = server.post(
        "/api/v1/hardware/arm/lease", headers={"Authorization": "Bearer \u00e9t\u00e9".encode("latin-1")}
    )
    assert r.status_code == 401


# ----------------------------------------------------------------------------- stop, PID


def test_protective_stop_needs_no_token_like_the_lab(server):
    h = lease(server)
    assert server.post("/api/v1/hardware/arm/arm", headers=h).status_code == 200
    assert server.get("/api/v1/hardware/arm/state").json()["armed"]
    r = server.post("/api/v1/hardware/arm/stop")  # no Authorization at all
    assert r.status_code == 200 and r.json()["ok"] and r.json()["state"]["stopped"]
    assert server.get("/api/v1/hardware/arm/state").json()["fault"] == "STOP"
    # everything else still needs the token
    assert server.post("/api/v1/hardware/arm/arm").status_code == 401


def test_stop_works_on_a_read_only_server(emulator):
    app = create_app(Settings(hardware=[f"arm={emulator}"]))
    with TestClient(app) as client:
        assert wait_for(lambda: client.get("/api/v1/hardware/arm/state").json()["connected"], 10)
        r = client.post("/api/v1/hardware/arm/stop")
        assert r.status_code == 200 and r.json()["ok"]
        assert client.post("/api/v1/hardware/arm/lease", headers=AUTH).status_code == 401
    app.state.hardware.close()


@pytest.mark.parametrize(
    "field, value",
    [("kp", 1e308), ("kp", GAIN_BOUNDS["kp"][1] * 1.01), ("ki", GAIN_BOUNDS["ki"][1] + 1), ("kd", 0.06)],
)
def test_pid_gains_outside_the_profile_bounds_are_422(server, field, value):
    h = lease(server)
    name = server.get("/api/v1/hardware/arm/state").json()["limits"][0]["name"]
    before = server.get("/api/v1/hardware/arm/pid").json()[name]
    body = {"joint": name, "kp": 10.0, "ki": 0.0, "kd": 0.0, field: value}
    r = server.post("/api/v1/hardware/arm/pid", headers=h, json=body)
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"] == ["body", field]
    assert server.get("/api/v1/hardware/arm/pid").json()[name] == before  # nothing applied
    ok = {"joint": name, "kp": GAIN_BOUNDS["kp"][1], "ki": 0.0, "kd": GAIN_BOUNDS["kd"][1]}
    assert server.post("/api/v1/hardware/arm/pid", headers=h, json=ok).status_code == 200
    assert (
        server.post("/api/v1/hardware/arm/pid", headers=h, json={"joint": name, **before}).status_code == 200
    )


def test_driver_refuses_unbounded_gains_before_sending(server):
    link: HardwareLink = server.app.state.hardware.links["arm"]
    before = link.pid(0)
    with pytest.raises(FieldError) as err:
        link.pid(0, (1e308, 0.0, 0.0))
    assert err.value.field == "kp"
    with pytest.raises(FieldError) as err:
        check_gains(1.0, float("nan"), 0.0)
    assert err.value.field == "ki"
    assert link.pid(0) == before


# ----------------------------------------------------------------------------- lease, watchdog


def test_armed_controller_without_a_live_lease_is_stopped_by_the_driver(server):
    """A stop lost on the line (simulated: the lease vanishes without one) is sent again by
    the next poll, so the polling never keeps an unleased robot armed."""
    h = lease(server)
    assert server.post("/api/v1/hardware/arm/arm", headers=h).status_code == 200
    link: HardwareLink = server.app.state.hardware.links["arm"]
    assert link.state().armed
    with link._mu:
        link._lease = None  # the lease is gone but no STOP was delivered
    assert wait_for(lambda: not link.state().armed, 5.0)
    assert any("armed without a live lease" in text for _, text in link.events)


# ----------------------------------------------------------------------------- trusted hosts


def test_trusted_hosts_on_the_rest_app():
    app = create_app(Settings(trusted_hosts=["lab.example.edu"], lab_port=8080))
    with TestClient(app) as c:
        r = c.get("/", headers={"Host": "evil.example"})
        assert r.status_code == 400 and "evil.example" not in r.text
        assert c.get("/api/v1/robots", headers={"Host": "evil.example:8000"}).status_code == 400
        for host in ("localhost:8000", "127.0.0.1:8000", "[::1]:8000", "192.168.10.20", "lab.example.edu"):
            r = c.get("/", headers={"Host": host})
            assert r.status_code == 200, host
        assert "http://lab.example.edu:8080" in c.get("/", headers={"Host": "lab.example.edu"}).text


#: Host headers and whether a trusted-hosts list of ["lab.example.edu"] lets them in
HOSTS = [
    (b"evil.example", False),
    (b"evil.example:8080", False),
    (b"lab.example.edu.evil.example", False),
    (b"", False),
    (b"lab.example.edu:99999999999999999999999999999", False),
    ("l\u00e9b.example".encode("latin-1"), False),
    (b"localhost:8080", True),
    (b"127.0.0.1:8080", True),
    (b"[::1]:8080", True),
    (b"192.168.10.20", True),
    (b"lab.example.edu", True),
    (b"LAB.example.edu.:8080", True),
]


def _raw_get(port: int, host: bytes, upgrade: bool = False) -> bytes:
    """The status line of a raw ``GET /`` with this ``Host`` (optionally a websocket upgrade)."""
    head = b"GET / HTTP/1.1\r\nHost: " + host + b"\r\nConnection: close\r\n"
    if upgrade:
        head += (
            b"Connection: Upgrade\r\nUpgrade: websocket\r\nSec-WebSocket-Version: 13\r\n"
            b"Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Protocol: viser-v1\r\n"
        )
    with socket.create_connection(("127.0.0.1", port), timeout=20) as s:
        s.sendall(head + b"\r\n")
        reply = b""
        while b"\r\n" not in reply:
            chunk = s.recv(4096)
            if not chunk:
                break
            reply += chunk
    return reply.split(b"\r\n", 1)[0]


def test_trusted_hosts_on_the_lab_port_match_the_rest_app():
    """viser's HTTP pages (and the websocket upgrade) refuse an untrusted Host with 400, by
    the same rules as the REST app (DNS rebinding on the lab's port)."""
    from conftest import free_port

    from app.lab.server import LabServer

    settings = Settings(trusted_hosts=["lab.example.edu"])
    lab = LabServer("127.0.0.1", free_port(), settings=settings)
    try:
        with TestClient(create_app(settings)) as c:
            for host, trusted in HOSTS:
                status = _raw_get(lab.port, host)
                assert status.startswith(b"HTTP/1.1 200" if trusted else b"HTTP/1.1 400"), (host, status)
                rest = c.get("/api/v1/robots", headers={"Host": host}).status_code
                assert rest == (200 if trusted else 400), (host, rest)
            assert _raw_get(lab.port, b"evil.example", upgrade=True).startswith(b"HTTP/1.1 400")
            assert _raw_get(lab.port, b"127.0.0.1", upgrade=True).startswith(b"HTTP/1.1 101")
    finally:
        lab.stop()


# ----------------------------------------------------------------------------- Dask


def test_local_cluster_refuses_clients_without_its_certificate():
    from distributed import Client
    from distributed.security import Security

    from app.jobs import JobManager

    manager = JobManager(n_workers=1, processes=False)
    manager.start()
    try:
        address = manager.client.scheduler.address
        assert address.startswith("tls://")
        assert manager.client.submit(sum, [1, 2]).result(timeout=30) == 3  # the server can
        for attempt in (
            lambda: Client(address.replace("tls://", "tcp://"), timeout="3s"),
            lambda: Client(address, timeout="3s", security=Security.temporary()),  # own CA
        ):
            with pytest.raises((OSError, TimeoutError, TypeError)):
                attempt().close()
    finally:
        manager.close()


def test_remote_scheduler_must_be_tls_with_credentials(tmp_path):
    with pytest.raises(ValueError, match="only tls://"):
        create_app(Settings(dask_scheduler="tcp://127.0.0.1:8786"))
    with pytest.raises(ValueError, match="needs --dask-tls"):
        create_app(Settings(dask_scheduler="tls://127.0.0.1:8786"))
    with pytest.raises(ValueError, match="missing"):
        create_app(Settings(dask_scheduler="tls://127.0.0.1:8786", dask_tls=str(tmp_path)))


def test_non_ascii_lease_header_is_a_409_not_a_500(server):
    lease(server)
    h = {**AUTH, "X-Parolab-Lease": "l\u00e9ase".encode("latin-1")}
    assert server.post("/api/v1/hardware/arm/heartbeat", headers=h).status_code == 409
    assert server.post("/api/v1/hardware/arm/arm", headers=h).status_code == 409


def test_cli_trusted_hosts_and_dask_tls_options():
    from app.__main__ import build_settings, parse_args

    st = build_settings(
        parse_args(
            ["--trusted-host", "lab.example.edu", "--dask-scheduler", "tls://h:8786", "--dask-tls", "/c"]
        )
    )
    assert "lab.example.edu" in st.trusted_hosts
    assert (st.dask_scheduler, st.dask_tls) == ("tls://h:8786", "/c")
