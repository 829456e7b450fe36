"""``python -m app``: start the REST API + landing page and the viser lab.

    python -m app [--host 127.0.0.1] [--port 8000] [--lab-port 8080] [--lab-workers N]
                  [--hardware NAME=SERIAL_PORT ...] [--camera URL] [--lighting lights]
                  [--dask-scheduler tls://HOST:PORT --dask-tls DIR] [--trusted-host NAME ...]
                  [--data-dir DIR] [--database-url URL] [--teacher-token TOKEN]

Prints both URLs and stops cleanly on Ctrl-C (SIGINT) or SIGTERM.
"""

from __future__ import annotations

import os

# Before numpy loads: small matrix products are faster single-threaded (kinematics is
# batch-vectorised; threads only oversubscribe the cores shared with the lab and Dask).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import signal
import sys
import threading

import uvicorn
from fastapi import FastAPI
from pydantic import ValidationError
from sqlalchemy.exc import SQLAlchemyError

from app.api import create_app
from app.hardware.driver import parse_hardware_option, startup_banner
from app.lab.classroom import Classroom
from app.lab.lighting import LIGHTINGS
from app.lab.server import LabServer
from app.lab.workers import ClassroomFront, LabWorkers, WorkerError, default_workers
from app.settings import Settings


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="python -m app", description=__doc__.splitlines()[0])
    p.add_argument("--host", default=None, help="bind address (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=None, help="REST API + landing page (8000)")
    p.add_argument("--lab-port", type=int, default=None, help="viser lab (8080)")
    p.add_argument(
        "--lab-workers",
        type=int,
        default=None,
        metavar="N",
        help="serve the lab's tabs from N worker processes behind the lab port (default: one "
        "per core; 1 runs the lab in this process, as --hardware needs)",
    )
    p.add_argument(
        "--hardware",
        action="append",
        type=_hardware_option,
        metavar="NAME=SERIAL_PORT",
        help="a real robot's controller (repeatable; any pyserial port or URL); control needs "
        "the token in PAROLAB_HARDWARE_TOKEN, without it hardware is read-only",
    )
    p.add_argument("--camera", default=None, metavar="URL", help="MJPEG stream for the real-robot panel")
    p.add_argument(
        "--lighting",
        dest="lab_lighting",
        choices=LIGHTINGS,
        default=None,
        help="the lab scene's lighting: environment (default, image-based) or lights (no HDRI: "
        "pages open ~5 s sooner in browsers without a GPU; also PAROLAB_LAB_LIGHTING)",
    )
    p.add_argument(
        "--dask-scheduler",
        default=None,
        metavar="tls://HOST:PORT",
        help="run workspace jobs on an existing Dask cluster secured with TLS (default: a "
        "LocalCluster started here with temporary certificates)",
    )
    p.add_argument(
        "--dask-tls",
        default=None,
        metavar="DIR",
        help="ca.pem, client.pem and client-key.pem for --dask-scheduler",
    )
    p.add_argument(
        "--trusted-host",
        action="append",
        dest="trusted_hosts",
        metavar="NAME",
        help="a host name browsers may reach this server by, besides localhost and IP addresses "
        "(repeatable; also PAROLAB_TRUSTED_HOSTS)",
    )
    p.add_argument(
        "--data-dir",
        default=None,
        metavar="DIR",
        help="saved designs (designs.sqlite3) and spilled workspace results (default: the per-user "
        "data directory, e.g. ~/.local/share/parolab; also PAROLAB_DATA_DIR)",
    )
    p.add_argument(
        "--database-url",
        default=None,
        metavar="URL",
        help="design database instead of SQLite, e.g. postgresql://USER@HOST/DB (also PAROLAB_DATABASE_URL)",
    )
    p.add_argument(
        "--teacher-token",
        default=None,
        metavar="TOKEN",
        help="turn on the teacher's view at /teacher, opened with this token (at least 16 "
        "characters; prefer PAROLAB_TEACHER_TOKEN: a command line is visible to other users)",
    )
    return p.parse_args(argv)


def _hardware_option(entry: str) -> str:
    try:
        parse_hardware_option(entry)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return entry


def _warm_up_kernels() -> None:
    """Make the Stewart FK's compiled tracker and start system ready while the servers start
    (in a fresh process the first FK otherwise waits ~9 s for numba's compiler, ~0.5 s for its
    on-disk cache)."""
    from app.warmup import warm_up_stewart

    print(f"ParoLab: Stewart FK kernels ready ({warm_up_stewart():.1f} s)", flush=True)


def build_settings(args: argparse.Namespace) -> Settings:
    overrides = {k: v for k, v in vars(args).items() if v is not None}
    return Settings(**overrides)


def _start_lab(settings: Settings, api: FastAPI) -> LabServer | LabWorkers:
    """The lab in this process, or in ``--lab-workers`` worker processes behind its port."""
    n = settings.lab_workers or default_workers(settings)
    if n > 1:
        pool = LabWorkers(settings.host, settings.lab_port, n, settings=settings)
        if settings.teacher_token is not None:
            api.state.classroom = ClassroomFront(pool, api.state.designs)
        return pool
    lab = LabServer(settings.host, settings.lab_port, settings=settings)
    lab.services["hardware"] = api.state.hardware
    lab.services["jobs"] = api.state.jobs
    lab.services["designs"] = api.state.designs  # share links: /design/<id> websocket paths
    if settings.teacher_token is not None:
        api.state.classroom = Classroom(lab, api.state.designs)
    return lab


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        settings = build_settings(args)
    except ValidationError as exc:  # e.g. a short PAROLAB_HARDWARE_TOKEN: refuse to start
        for e in exc.errors():
            field = ".".join(str(x) for x in e.get("loc", ()))
            print(f"ParoLab: {field}: {e['msg'].removeprefix('Value error, ')}", file=sys.stderr, flush=True)
        return 2
    try:
        api = create_app(settings)
        api.state.designs.open()  # migrate now: a bad database stops the start, not a save
    except ValueError as exc:  # e.g. an unauthenticated --dask-scheduler, a newer database
        print(f"ParoLab: {exc}", file=sys.stderr, flush=True)
        return 2
    except SQLAlchemyError as exc:
        print(f"ParoLab: the design database cannot be opened: {exc}", file=sys.stderr, flush=True)
        return 2
    except OSError as exc:  # e.g. a --data-dir that is a file (the results spill there too)
        print(f"ParoLab: cannot use the data directory: {exc}", file=sys.stderr, flush=True)
        return 2
    threading.Thread(target=_warm_up_kernels, name="stewart-warm-up", daemon=True).start()
    try:
        lab = _start_lab(settings, api)
    except (ValueError, OSError, WorkerError) as exc:  # e.g. --lab-workers 2 with --hardware
        print(f"ParoLab: {exc}", file=sys.stderr, flush=True)
        return 2
    api.state.jobs.start_in_background()  # the workspace cluster warms up while we serve
    banner = startup_banner(settings.hardware, settings.hardware_token)
    if banner:
        print(banner, flush=True)
    config = uvicorn.Config(api, host=settings.host, port=settings.port, log_level="warning")
    server = uvicorn.Server(config)
    stop = threading.Event()

    def _signal(_sig: int, _frame: object) -> None:
        stop.set()
        server.should_exit = True

    signal.signal(signal.SIGINT, _signal)
    signal.signal(signal.SIGTERM, _signal)
    thread = threading.Thread(target=server.run, name="uvicorn", daemon=True)
    thread.start()
    while not server.started and thread.is_alive() and not stop.is_set():
        stop.wait(0.05)  # print the URLs only once both servers accept connections
    if not thread.is_alive():
        lab.stop()
        print(f"ParoLab: the REST API could not start on {settings.host}:{settings.port}", flush=True)
        return 1
    print(f"ParoLab REST API + landing page: http://{settings.host}:{settings.port}/", flush=True)
    print(f"ParoLab lab:                     http://{settings.host}:{lab.port}/", flush=True)
    print("Press Ctrl-C to stop.", flush=True)
    try:
        while not stop.is_set() and thread.is_alive():
            stop.wait(0.5)
    finally:
        server.should_exit = True
        thread.join(timeout=5)
        lab.stop()
        print("ParoLab stopped.", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
