"""Saved designs: time of one save (validation + durable commit) and one read through the REST
API, on SQLite in a temporary data directory or on ``--database-url``.

    python tests/bench/bench_designs.py [--saves 200] [--database-url postgresql://...]

Prints the median and p95 in milliseconds of ``POST /api/v1/designs`` per robot kind and of
``GET /api/v1/designs/{id}``.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time

from fastapi.testclient import TestClient

import robots
from app.api import create_app
from app.settings import Settings


def _ms(samples: list[float]) -> str:
    s = sorted(samples)
    return f"median {1e3 * statistics.median(s):6.2f} ms  p95 {1e3 * s[int(0.95 * (len(s) - 1))]:6.2f} ms"


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--saves", type=int, default=200)
    p.add_argument("--database-url", default=None)
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as data:
        settings = Settings(data_dir=data, database_url=args.database_url, trusted_hosts=["testserver"])
        with TestClient(create_app(settings)) as client:
            ids = []
            for kind in ("2rpr-pr", "5r", "3rpr", "stewart"):
                r = robots.get(kind)
                body = {"title": kind, "kind": kind, "joints": r.joints_dict(r.home(r.default_geometry))}
                client.post("/api/v1/designs", json=body)  # warm-up (numba, connections)
                times = []
                for _ in range(args.saves):
                    t0 = time.perf_counter()
                    resp = client.post("/api/v1/designs", json=body)
                    times.append(time.perf_counter() - t0)
                    assert resp.status_code == 201, resp.text
                    ids.append(resp.json()["id"])
                print(f"POST /designs {kind:8s} {_ms(times)}")
            times = []
            for design_id in ids[: args.saves]:
                t0 = time.perf_counter()
                assert client.get(f"/api/v1/designs/{design_id}").status_code == 200
                times.append(time.perf_counter() - t0)
            print(f"GET  /designs/{{id}}     {_ms(times)}")


if __name__ == "__main__":
    main()
