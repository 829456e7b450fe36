"""Workspace jobs beyond the 2RPR-PR: the README's HyReCRo example (scaled down), constant
orientation by both constraints, intermediate coordinates, 3D exports; and the 503 when the
Dask cluster cannot be reached. Every returned point is re-derived from its joints through the
chain FK (``kinematics.hyrecro.forward``), not through the map that produced it."""

from __future__ import annotations

import io
import socket
from collections.abc import Iterator

import numpy as np
import pytest
from conftest import jobs_client, run_job
from fastapi.testclient import TestClient

import robots
from app.api import create_app
from app.settings import Settings
from kinematics import hyrecro as K

#: the README example's geometry; box, seeds and budget scaled down from 100^3 cells, 10^4 seeds
README_GEOMETRY = {"b": 4, "p": 4, "h": 16, "t": 15.6, "rho0": 19, "drho": 6}
GG = {"seeds": 400, "seed_beta": 0.1, "Nc": 2, "nf_max": 4, "omega": 1.01, "sigma_init_factor": 0.1667}
R_TRANSITION = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # Rz(pi/2), (6.14)


@pytest.fixture(scope="module")
def api() -> Iterator[TestClient]:
    yield from jobs_client()


def run(api: TestClient, body: dict, timeout: float = 100.0) -> tuple[dict, str]:
    return run_job(api, "/api/v1/robots/hyrecro/workspace", body, timeout)


def npz(api: TestClient, job: str, subset: str = "all") -> dict:
    r = api.get(f"/api/v1/jobs/{job}/points", params={"format": "npz", "subset": subset})
    assert r.status_code == 200
    return dict(np.load(io.BytesIO(r.content)))


def geometry() -> tuple:
    r = robots.get("hyrecro")
    return r.geometry(README_GEOMETRY).g


def test_readme_hyrecro_example_scaled_down_with_3d_exports(api):
    body = {
        "geometry": README_GEOMETRY,
        "method": "gg",
        "box": {"min": [-70, -30, -45], "max": [70, 70, 45], "cells": [14, 10, 9]},
        "gg": GG,
        "collisions": True,
        "time_budget_s": 30,
        "seed": 1,
    }
    res, job = run(api, body)
    assert res["axes"] == ["T14", "T24", "T34"]
    assert res["points"] > 500 and 0 < res["boundary_cells"] < res["cells_reached"] <= 14 * 10 * 9
    data = npz(api, job)
    pts, q = data["points"], data["joints"]
    assert pts.shape == (res["points"], 3) and q.shape == (res["points"], 10)
    assert list(data["joint_names"]) == list(K.JOINTS)
    g = geometry()
    # the joints are in their limits and the chain FK puts foot B at the stored point
    assert np.all((q[:, :8] >= g[2] - 1e-9) & (q[:, :8] <= g[2] + g[3] + 1e-9))
    f = K.forward(g, q)
    assert f.real.all()
    assert np.abs(np.real(f.T_B_A[:, :3, 3]) - pts).max() < 1e-8
    # collision-free postures only (collisions: true)
    hy = robots.get("hyrecro")
    sample = np.linspace(0, len(q) - 1, 40).astype(int)
    assert not any(hy.collides(hy.geometry(README_GEOMETRY), q[i], None) for i in sample)
    # 3D PLY: one vertex per point with all three coordinates; boundary subset = boundary cells
    ply = api.get(f"/api/v1/jobs/{job}/points", params={"format": "ply"}).content
    head, rows = ply.split(b"end_header\n", 1)
    assert f"element vertex {len(pts)}".encode() in head and b"axes T14 T24 T34" in head
    np.testing.assert_allclose(np.frombuffer(rows, "<f4").reshape(-1, 3), pts, rtol=1e-6, atol=1e-4)
    edge = npz(api, job, "boundary")
    assert edge["points"].shape == (res["boundary_cells"], 3)
    assert int(data["boundary"].sum()) == res["boundary_cells"]
    lo, hi = np.array([-70, -30, -45]), np.array([70, 70, 45])
    assert np.all((edge["points"] >= lo) & (edge["points"] <= hi))


def constant_orientation(constraint: str, box: dict, **extra) -> dict:
    return {
        "geometry": README_GEOMETRY,
        "type": "constant-orientation",
        "orientation": {"T": R_TRANSITION.tolist()},
        "constraint": constraint,
        "box": box,
        "collisions": True,
        "time_budget_s": 20,
        "seed": 2,
        **extra,
    }


def test_constant_orientation_by_solving_q_dep(api):
    """6.5.2.2: foot B at the plane-transition orientation Rz(pi/2) of (6.14), points (x, y)
    in z = 0 from the seven independent lengths."""
    box = {"min": [-70, -30], "max": [70, 70], "cells": [20, 14]}
    res, job = run(api, constant_orientation("solve", box, method="gg", gg=GG))
    data = npz(api, job)
    pts, q = data["points"], data["joints"]
    assert res["axes"] == ["T14", "T24"] and pts.shape[1] == 2 and len(pts) > 100
    assert list(data["joint_names"]) == ["l1A", "l2A", "r2A", "l1B", "r1B", "l2B", "r2B"]
    # each point is a posture with exactly that orientation in z = 0: complete q_ind with
    # thetaA = thetaB in {0, pi} and an r1A found here by root finding on the chain FK
    g = geometry()
    for i in np.linspace(0, len(q) - 1, 12).astype(int):
        assert _completes_to_transition(g, q[i], pts[i]), (q[i], pts[i])


def test_constant_orientation_by_the_inequalities(api):
    """6.5.2.1: all ten joints sampled, kept when the narrow inequalities (6.16) hold."""
    box = {"min": [-70, -30, -45], "max": [70, 70, 45], "cells": [14, 10, 9]}
    body = constant_orientation("inequalities", box, method="uniform", points=200_000)
    res, job = run(api, {**body, "time_budget_s": 8})  # ~3e-6 of the samples pass (6.16)
    data = npz(api, job)
    pts, q = data["points"], data["joints"]
    print(f"{len(pts)} points kept of {res}")
    assert res["axes"] == ["T14", "T24", "T34"] and pts.shape[1] == 3 and len(pts) >= 3, res
    g = geometry()
    T = np.real(K.forward(g, q).T_B_A)
    assert np.abs(T[:, :3, 3] - pts).max() < 1e-8
    # within the thresholds of (6.16): |z| < 0.5 cm and nearly Rz(pi/2)
    assert np.abs(T[:, 2, 3]).max() < 0.5
    assert np.abs(T[:, :3, :3] - R_TRANSITION).max() < 0.35
    # and not just any posture: a random in-limit posture is far from it
    rng = np.random.default_rng(0)
    qr = np.concatenate([g[2] + g[3] * rng.random((200, 8)), rng.uniform(-np.pi, np.pi, (200, 2))], 1)
    Tr = np.real(K.forward(g, qr).T_B_A)
    assert np.median(np.abs(Tr[:, :3, :3] - R_TRANSITION).max(axis=(1, 2))) > 0.5


def _completes_to_transition(g: tuple, q_ind: np.ndarray, point: np.ndarray) -> bool:
    """Whether lengths ``q_ind`` (l1A, l2A, r2A, l1B, r1B, l2B, r2B), thetaA = thetaB = 0 or
    pi and some r1A in its limits give foot B at ``point`` (x, y, z = 0) with R = Rz(pi/2)."""
    from scipy.optimize import brentq

    rho0, rho1 = g[2], g[2] + g[3]
    l1A, l2A, r2A, l1B, r1B, l2B, r2B = q_ind

    def T_of(r1A: np.ndarray | float, theta: float) -> np.ndarray:
        r1A = np.atleast_1d(r1A)
        n = len(r1A)
        qs = np.column_stack(
            [
                np.full(n, l1A),
                r1A,
                *(np.full(n, v) for v in (l2A, r2A, l1B, r1B, l2B, r2B)),
                np.full((n, 2), theta),
            ]
        )
        return np.real(K.forward(g, qs).T_B_A)

    def angle_error(r1A: np.ndarray, theta: float) -> np.ndarray:
        T = T_of(r1A, theta)
        return np.angle(np.exp(1j * (np.arctan2(T[:, 1, 0], T[:, 0, 0]) - np.pi / 2)))

    grid = np.linspace(rho0, rho1, 401)
    for theta in (0.0, np.pi):
        e = angle_error(grid, theta)
        for k in np.flatnonzero((np.sign(e[:-1]) != np.sign(e[1:])) & (np.abs(e[:-1] - e[1:]) < 1.0)):
            r = brentq(lambda v, th=theta: float(angle_error(v, th)[0]), grid[k], grid[k + 1], xtol=1e-13)
            T = T_of(r, theta)[0]
            if (
                np.abs(T[:3, :3] - R_TRANSITION).max() < 1e-7
                and abs(T[2, 3]) < 1e-6
                and np.abs(T[:2, 3] - point).max() < 1e-6
            ):
                return True
    return False


def test_intermediate_coordinates_reach_the_same_workspace(api):
    """Algorithm 2 samples (phi1A, phi2A, phi1B, phi2B, sA, sB, thetaA, thetaB): its points
    must be postures the actuated sampling reaches too (same cells), in joint limits."""
    base = {
        "geometry": README_GEOMETRY,
        "method": "uniform",
        "box": {"min": [-70, -30, -45], "max": [70, 70, 45], "cells": [14, 10, 9]},
        "collisions": False,
        "points": 20_000,
        "seed": 3,
    }
    res_i, job_i = run(api, {**base, "coordinates": "intermediate"})
    res_a, job_a = run(api, base)
    di, da = npz(api, job_i), npz(api, job_a)
    assert list(di["joint_names"]) == ["phi1A", "phi2A", "phi1B", "phi2B", "sA", "sB", "thetaA", "thetaB"]
    assert res_i["points"] > 1000 and res_a["points"] > 1000
    reach_i, reach_a = di["counts"] > 0, da["counts"] > 0
    # the two samplings see the same workspace: most cells of either are cells of the other
    both = (reach_i & reach_a).sum()
    assert both > 0.6 * reach_i.sum() and both > 0.3 * reach_a.sum(), (both, reach_i.sum(), reach_a.sum())
    # each intermediate sample is a posture: the module angles are within WS_pm
    pm = K.phi_limit(geometry())
    assert np.abs(di["joints"][:, :4]).max() <= pm + 1e-9
    assert np.all((di["joints"][:, 4:6] >= 0) & (di["joints"][:, 4:6] <= 1))


def test_unreachable_cluster_is_503_and_the_rest_keeps_serving(tmp_path):
    from distributed.security import Security

    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    sec = Security.temporary()  # valid client credentials (a remote scheduler must be TLS)
    (tmp_path / "ca.pem").write_text(sec.tls_ca_file)
    (tmp_path / "client.pem").write_text(sec.tls_client_cert)
    (tmp_path / "client-key.pem").write_text(sec.tls_client_key)
    app = create_app(Settings(dask_scheduler=f"tls://127.0.0.1:{port}", dask_tls=str(tmp_path)))
    body = {"method": "gg", "box": {"min": [-3, -2], "max": [3, 2], "cells": [8, 8]}}
    with TestClient(app) as c:
        r = c.post("/api/v1/robots/2rpr-pr/workspace", json=body)
        assert r.status_code == 503, r.text
        assert "Dask cluster unavailable" in r.json()["detail"]
        assert c.get("/api/v1/robots").status_code == 200
        assert c.get("/api/v1/jobs/nope").status_code == 404
