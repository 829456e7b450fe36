"""REST load on loopback: single 2RPR-PR FK calls from 1, 8 and 60 concurrent connections.
A script, not a test: prints requests per second, p50 and p99 latency per level, then where
the time of one request goes (measured in-process, stage by stage).

    .venv/bin/python tests/bench/bench_load.py [--seconds 5] [--levels 1,8,60] [--repeat 3]
        [--kind 2rpr-pr] [--py-spy /tmp/spy.txt] [--before DIR]

The server is uvicorn in a child process on a free 127.0.0.1 port (stopped at the end);
each run lasts ``--seconds`` (bounded) with keep-alive connections. ``--before DIR`` also
serves an older checkout (e.g. ``git archive <commit> | tar -x -C DIR``) and alternates the
runs of the two, so that a drifting machine load hits both alike. ``--py-spy FILE`` records
the server's GIL-holding stacks at the highest level (``pip install py-spy``; it needs
permission to attach) and prints where that time goes.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import shutil
import socket
import statistics
import subprocess
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

import httpx  # noqa: E402
import psutil  # noqa: E402

BODIES = {
    "2rpr-pr": {"joints": {"l1": 0.9, "l2": 1.2}},
    "5r": {"joints": {"theta1": 1.9, "theta2": 1.2}},
    "delta": {"joints": {"theta1": 0.1, "theta2": 0.2, "theta3": 0.3}},
}

SERVER = (
    "import uvicorn; from app.api import create_app; "
    "uvicorn.run(create_app(), host='127.0.0.1', port={port}, log_level='warning')"
)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(port: int, app_dir: Path = ROOT) -> subprocess.Popen:
    """uvicorn serving ``create_app()`` of the checkout at ``app_dir`` (its ``app`` package
    comes first on the child's path: compare against an exported older commit)."""
    proc = subprocess.Popen([sys.executable, "-c", SERVER.format(port=port)], cwd=app_dir)
    end = time.monotonic() + 60
    while time.monotonic() < end:
        try:
            if httpx.get(f"http://127.0.0.1:{port}/api/v1/robots", timeout=1).status_code == 200:
                return proc
        except httpx.HTTPError:
            time.sleep(0.2)
    proc.kill()
    raise RuntimeError("server did not start")


async def _post_loop(host: str, port: int, path: str, content: bytes, end: float, out: list[float]) -> int:
    """One keep-alive HTTP/1.1 connection posting ``content`` back to back until ``end``
    (raw asyncio streams: a client library's own CPU time would dominate on a loaded
    machine); appends each latency to ``out``, returns the count of non-200 answers."""
    reader, writer = await asyncio.open_connection(host, port)
    head = (
        f"POST {path} HTTP/1.1\r\nHost: {host}:{port}\r\nContent-Type: application/json\r\n"
        f"Content-Length: {len(content)}\r\n\r\n"
    ).encode()
    errors = 0
    try:
        while time.perf_counter() < end:
            t = time.perf_counter()
            writer.write(head + content)
            status = await reader.readline()
            length = 0
            while (line := await reader.readline()) not in (b"\r\n", b""):
                name, _, value = line.decode("latin-1").partition(":")
                if name.lower() == "content-length":
                    length = int(value)
            await reader.readexactly(length)
            out.append(time.perf_counter() - t)
            errors += b" 200 " not in status
    finally:
        writer.close()
    return errors


async def run_level(url: str, body: dict, connections: int, seconds: float) -> dict[str, float]:
    """``connections`` clients, each on its own keep-alive connection, posting ``body``
    back to back for ``seconds``; percentiles of the latencies of every request."""
    u = httpx.URL(url)
    latencies: list[float] = []
    content = json.dumps(body).encode()
    end = time.perf_counter() + seconds
    t0 = time.perf_counter()
    errors = await asyncio.gather(
        *(_post_loop(u.host, u.port or 80, u.path, content, end, latencies) for _ in range(connections))
    )
    wall = time.perf_counter() - t0
    q = statistics.quantiles(latencies, n=100)
    return {
        "n": len(latencies),
        "rps": len(latencies) / wall,
        "p50": q[49],
        "p99": q[98],
        "errors": sum(errors),
    }


def stages(kind: str, body: dict, repeat: int = 2000) -> dict[str, float]:
    """Median microseconds of each stage of one FK request, in this process."""
    import robots
    from app.api import schemas
    from app.api.responses import FastJSONResponse
    from app.api.routers.robots import fk_solutions

    robot = robots.get(kind)
    raw = json.dumps(body).encode()
    out: dict[str, list[float]] = {k: [] for k in ("json+pydantic", "checks", "fk", "to JSON", "encode")}
    for _ in range(repeat):
        t0 = time.perf_counter()
        req = schemas.FKRequest.model_validate_json(raw)
        t1 = time.perf_counter()
        g = robot.geometry(req.geometry)
        q = robot.parse_joints(req.joints)
        t2 = time.perf_counter()
        sols = robot.fk(g, q)
        inside = robot.within_limits(g, q).tolist()
        t3 = time.perf_counter()
        content = {"solutions": fk_solutions(robot, sols, [()], None)[0], "joints_within_limits": inside}
        t4 = time.perf_counter()
        FastJSONResponse(content)
        t5 = time.perf_counter()
        for k, a, b in zip(out, (t0, t1, t2, t3, t4), (t1, t2, t3, t4, t5), strict=True):
            out[k].append((b - a) * 1e6)
    return {k: statistics.median(v) for k, v in out.items()}


def py_spy(pid: int, seconds: float, out: str) -> subprocess.Popen | None:
    """``py-spy record`` of the threads holding the GIL in process ``pid`` (None if absent)."""
    spy_bin = shutil.which("py-spy") or str(Path(sys.executable).with_name("py-spy"))
    if not Path(spy_bin).exists():
        return None
    cmd = [spy_bin, "record", "--pid", str(pid), "--format", "raw", "--output", out]
    cmd += ["--duration", str(max(1, int(seconds))), "--threads", "--gil", "--nonblocking"]
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


#: how the GIL-holding samples of the server are grouped (deepest matching frame wins)
PROFILE_GROUPS = [
    ("maths (robots/, kinematics/)", ("kinematics/", "robots/")),
    ("pydantic validation", ("pydantic",)),
    ("response JSON", ("responses.py", "msgspec", "fk_solution")),
    ("thread pool hand-off (anyio, queue, threading)", ("anyio/", "queue.py", "threading.py")),
    ("uvicorn + h11 HTTP", ("uvicorn/", "h11/")),
    ("fastapi/starlette routing, deps, middleware", ("fastapi/", "starlette/", "app/api/")),
    ("asyncio event loop", ("asyncio/",)),
]


def profile_summary(raw: str) -> list[tuple[str, float]]:
    """Share of the samples of a ``py-spy --format raw`` file per :data:`PROFILE_GROUPS`."""
    counts: dict[str, int] = {}
    for line in Path(raw).read_text().splitlines():
        stack, _, n = line.rpartition(" ")
        label = "other"
        for frame in reversed(stack.split(";")):
            label = next((g for g, keys in PROFILE_GROUPS if any(k in frame for k in keys)), "")
            if label:
                break
        counts[label or "other"] = counts.get(label or "other", 0) + int(n)
    total = sum(counts.values()) or 1
    return sorted(((k, v / total) for k, v in counts.items()), key=lambda kv: -kv[1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--levels", default="1,8,60")
    ap.add_argument("--kind", default="2rpr-pr", choices=sorted(BODIES))
    ap.add_argument("--repeat", type=int, default=3, help="runs per level; the median run is printed")
    ap.add_argument("--app-dir", type=Path, default=ROOT, help="checkout whose server is measured")
    ap.add_argument(
        "--before", type=Path, default=None, help="an older checkout measured too, runs alternating"
    )
    ap.add_argument("--py-spy", dest="py_spy", default=None, help="profile the top level into FILE(.before)")
    args = ap.parse_args()
    levels = [int(v) for v in args.levels.split(",")]
    dirs = {"after": args.app_dir} if args.before is None else {"before": args.before, "after": args.app_dir}
    servers = {}
    try:
        for name, d in dirs.items():
            port = free_port()
            servers[name] = (start_server(port, d), f"http://127.0.0.1:{port}/api/v1/robots/{args.kind}/fk")
        body = BODIES[args.kind]
        for _, url in servers.values():
            asyncio.run(run_level(url, body, 4, 1.0))  # warm-up
        print(
            f"{args.kind} FK, {args.seconds:g} s per run, median of {args.repeat} runs, loopback, keep-alive"
        )
        runs: dict[tuple[str, int], list[dict[str, float]]] = {}
        for c in levels:
            for _ in range(args.repeat):
                for name, (proc, url) in servers.items():  # alternate: the machine's load drifts
                    spy = None
                    if args.py_spy and c == max(levels) and not runs.get((name, c)):
                        out = args.py_spy + ("" if name == "after" else f".{name}")
                        spy = py_spy(proc.pid, args.seconds, out)
                    cpu0 = sum(psutil.Process(proc.pid).cpu_times()[:2])
                    r = asyncio.run(run_level(url, body, c, args.seconds))
                    # server CPU per request: far less sensitive to a loaded machine than latency
                    r["cpu_ms"] = (sum(psutil.Process(proc.pid).cpu_times()[:2]) - cpu0) / r["n"] * 1e3
                    runs.setdefault((name, c), []).append(r)
                    if spy is not None:
                        spy.wait(timeout=60)
    finally:
        for proc, _ in servers.values():
            proc.terminate()
            proc.wait(timeout=20)
    for name, d in dirs.items():
        print(f"\n{name}: {d}")
        print(
            f"{'conns':>5} {'req/s':>8} {'p50 ms':>8} {'p99 ms':>8} {'cpu ms/req':>10} {'n':>7} {'errors':>6}"
        )
        for c in levels:
            rs = sorted(runs[(name, c)], key=lambda x: x["p50"])
            r = rs[len(rs) // 2]
            ms = f"{r['p50'] * 1e3:>8.2f} {r['p99'] * 1e3:>8.2f}"
            cpu = statistics.median(x["cpu_ms"] for x in rs)
            print(f"{c:>5} {r['rps']:>8.0f} {ms} {cpu:>10.3f} {r['n']:>7} {r['errors']:>6}")
        out = (args.py_spy or "") + ("" if name == "after" else f".{name}")
        if args.py_spy and Path(out).is_file():
            print(f"  where the GIL goes at {max(levels)} connections (py-spy --gil):")
            for label, share in profile_summary(out):
                print(f"    {share * 100:5.1f}%  {label}")
    print("\none request of the current checkout, in-process stages (median microseconds):")
    for k, v in stages(args.kind, body).items():
        print(f"  {k:<14} {v:8.1f}")


if __name__ == "__main__":
    main()
