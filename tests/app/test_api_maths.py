"""The maths behind REST answers, checked by value: singular points are singular (each
determinant written out here from the frames in the module docstrings, not taken from the
module), cusps are triple FK solutions, tracked batches follow one solution through a
crossing. Where a singular pose is a double FK root it is only known to about sqrt(eps), so
those determinants get 1e-6 of the design scale (away from singularities they are ~0.1-1)."""

from __future__ import annotations

import numpy as np
import pytest

import robots

API = "/api/v1/robots"


def fk_batch(client, kind, joints, track, geometry=None):
    """``(steps, m, k)`` complex poses of a batch FK over REST, and the real flags."""
    r = robots.get(kind)
    body = {"joints": {n: joints[:, i].tolist() for i, n in enumerate(r.joint_names)}, "track": track}
    if geometry is not None:
        body["geometry"] = geometry
    resp = client.post(f"{API}/{kind}/fk", json=body)
    assert resp.status_code == 200, resp.text
    batch = resp.json()["batch"]
    names = r.pose_names
    z = np.array(
        [[[s["pose"][n] + 1j * (s["imag"] or {}).get(n, 0.0) for n in names] for s in row] for row in batch]
    )
    return z, np.array([[s["real"] for s in row] for row in batch])


def points(curve, kind):
    r = robots.get(kind)
    q = np.array([[p["joints"][n] for n in r.joint_names] for p in curve["points"]])
    x = np.array([[p["pose"][n] for n in r.pose_names] for p in curve["points"]])
    return q, x


def cross2(u, v):
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


# ----------------------------------------------------------------------------- tracking


def test_5r_tracked_batch_follows_the_solutions_through_a_crossing(client):
    """On this joint path a complex pair of assembly modes meets (a parallel singularity) and
    goes on as two real modes: the mode index (P left of B1 -> B2) and the continuation part
    ways there. Tracked, each label takes at every step the nearer continuation."""
    a, b = np.array([2.28192047, 0.26050853]), np.array([-1.25844731, -0.48577052])
    q = a + np.linspace(0.0, 1.0, 81)[:, None] * (b - a)
    plain, real = fk_batch(client, "5r", q, track=False)
    tracked, real_t = fk_batch(client, "5r", q, track=True)
    assert not real[0].any() and real[-1].all()  # a complex pair that becomes real
    differs = np.abs(tracked - plain).max(axis=(1, 2)) > 1e-9
    assert not differs[:15].any() and differs[-1]  # same start, labels swapped after the meeting
    # each step: the same two solutions, and the tracked order is the nearest-neighbour one
    for k in range(len(q)):
        assert {tuple(np.round(s, 9)) for s in tracked[k]} == {tuple(np.round(s, 9)) for s in plain[k]}
    step = np.abs(np.diff(tracked, axis=0)).sum(axis=(1, 2))
    swapped = np.abs(tracked[1:, ::-1] - tracked[:-1]).sum(axis=(1, 2))
    assert np.all(step <= swapped + 1e-12)


def test_stewart_tracked_batch_keeps_the_pose_it_started_from(client):
    """Joints along a smooth pose path: the label that starts at the path's pose is that pose
    at every step (the other 39 solutions never take its place)."""
    r = robots.get("stewart")
    g = r.default_geometry
    t = np.linspace(0.0, 1.0, 8)[:, None]
    x = np.array([0.3, -0.1, 0.65, 0.63, 0.0, 0.3]) + t * np.array([0.05, -0.04, 0.05, 0.1, -0.05, 0.15])
    q = np.real(r.ik(g, x).joints[:, 0, :])
    z, real = fk_batch(client, "stewart", q, track=True)
    label = int(np.argmin(np.abs(z[0] - x[0]).max(axis=-1)))
    assert np.abs(z[0, label] - x[0]).max() < 1e-8
    assert np.abs(z[:, label] - x).max() < 1e-8 and real[:, label].all()


def test_hyrecro_tracked_batch_is_the_chain_fk_of_every_step(client):
    from kinematics import hyrecro as K

    r = robots.get("hyrecro")
    g = r.default_geometry
    step = np.array([0.5, -0.5, 0.3, 0.2, -0.4, 0.1, 0.2, 0.3, 0.4, -0.3])
    q = r.home(g) + np.linspace(0.0, 1.0, 6)[:, None] * step
    body = {"joints": {n: q[:, i].tolist() for i, n in enumerate(r.joint_names)}}
    tracked = client.post(f"{API}/hyrecro/fk", json={**body, "track": True}).json()["batch"]
    plain = client.post(f"{API}/hyrecro/fk", json={**body, "track": False}).json()["batch"]
    assert tracked == plain and all(len(row) == 1 and row[0]["real"] for row in tracked)
    T = np.array([row[0]["pose"]["T"] for row in tracked])
    assert np.abs(T - K.forward(g.g, q).T_B_A).max() < 1e-12
    assert np.abs(np.diff(T, axis=0)).max() > 1e-2  # the steps do move the foot


# ----------------------------------------------------------------------------- singularities


def test_5r_singular_points_are_singular(client):
    g = robots.get("5r").default_geometry
    l1, l2, l3, l4, d = g.g
    curves = client.post(f"{API}/5r/singularities", json={"samples": 61}).json()["curves"]
    kinds = {c["type"] for c in curves}
    assert kinds == {"parallel", "serial"}
    for c in curves:
        q, p = points(c, "5r")
        b1 = l1 * np.stack([np.cos(q[:, 0]), np.sin(q[:, 0])], -1)
        b2 = np.array([d, 0.0]) + l4 * np.stack([np.cos(q[:, 1]), np.sin(q[:, 1])], -1)
        # the pose is assembled with these joints
        assert np.abs(np.linalg.norm(p - b1, axis=-1) - l2).max() < 1e-9
        assert np.abs(np.linalg.norm(p - b2, axis=-1) - l3).max() < 1e-9
        if c["type"] == "parallel":  # P, B1, B2 aligned (to the sqrt(eps) of a double root)
            assert np.abs(cross2(p - b1, p - b2)).max() < 1e-6
        else:  # the labelled leg stretched or folded: A_j, B_j, P aligned
            a_j, b_j = (np.zeros(2), b1) if "leg 1" in c["label"] else (np.array([d, 0.0]), b2)
            assert np.abs(cross2(b_j - a_j, p - b_j)).max() < 1e-6, c["label"]


def test_3rrr_singular_points_are_singular(client):
    geo = client.get(f"{API}/3rrr").json()["geometry"]
    a, b, h = np.array(geo["a"]), np.array(geo["b"]), geo["h"]
    o = np.array([[0.0, 0.0], [geo["c2x"], 0.0], [geo["c3x"], geo["c3y"]]])
    t = np.array([np.pi / 6, 5 * np.pi / 6, -np.pi / 2])  # (7.17)-(7.19)
    for body in ({"samples": 61}, {"fixed": "alpha2", "value": 0.4, "samples": 61}):
        curves = client.post(f"{API}/3rrr/singularities", json=body).json()["curves"]
        assert {c["type"] for c in curves} == {"parallel", "serial"}
        n = 0
        for c in curves:
            q, x = points(c, "3rrr")
            n += len(q)
            A = o + a[:, None] * np.stack([np.cos(q), np.sin(q)], -1)
            phi = x[:, 2:3] + t
            B = x[:, None, :2] - h / np.sqrt(3) * np.stack([np.cos(phi), np.sin(phi)], -1)
            assert np.abs(np.linalg.norm(B - A, axis=-1) - b).max() < 1e-9  # assembled
            if c["type"] == "parallel":  # the distal lines A_j B_j concurrent or parallel
                u = B - A
                rows = np.concatenate([u, cross2(B - x[:, None, :2], u)[..., None]], axis=-1)
                assert np.abs(np.linalg.det(rows)).max() < 1e-9
            else:  # some leg stretched or folded
                assert np.abs(cross2(A - o, B - A)).min(axis=-1).max() < 1e-7
        assert n > 50


@pytest.mark.parametrize("body", [{"samples": 61}, {"slice": "pose", "samples": 61}], ids=["joints", "pose"])
def test_delta_singular_points_are_singular(client, body):
    geo = client.get(f"{API}/delta").json()["geometry"]
    R, r, la, lb = geo["R"], geo["r"], geo["la"], geo["lb"]
    phi = np.deg2rad([0.0, 120.0, 240.0])
    u = np.stack([np.cos(phi), np.sin(phi), np.zeros(3)], -1)
    ez = np.array([0.0, 0.0, 1.0])
    curves = client.post(f"{API}/delta/singularities", json=body).json()["curves"]
    assert curves
    for c in curves:
        q, p = points(c, "delta")
        cq, sq = np.cos(q)[..., None], np.sin(q)[..., None]
        C = (R + la * cq - r) * u - la * sq * ez  # sphere centres E_i - r u_i
        w = p[:, None, :] - C
        assert np.abs(np.linalg.norm(w, axis=-1) - lb).max() < 1e-9  # assembled
        if c["type"] == "parallel":  # det J_pose: rows P - C_i (~1 away from singular; the
            # pose of a double root is known to about sqrt(eps) only)
            assert np.abs(np.linalg.det(w)).max() < 1e-5 * lb**3
        else:  # det J_joints: (P - C_i) . dC_i/dtheta_i vanishes for some arm
            dC = -la * sq * u - la * cq * ez
            assert np.abs(np.sum(w * dC, axis=-1)).min(axis=-1).max() < 1e-7


def test_2rprpr_determinant_vanishes_at_every_singular_point(client):
    from kinematics.rprpr import det_jpose

    curves = client.post(f"{API}/2rpr-pr/singularities", json={"samples": 181}).json()["curves"]
    n = 0
    g = robots.get("2rpr-pr").default_geometry
    for c in curves:
        q, x = points(c, "2rpr-pr")
        assert np.abs(det_jpose(g.g, x)).max() < 1e-9
        # and FK at those joints has a double solution there (where the legs have a length:
        # the locus also reaches l1 = 0, which the API refuses as a leg length)
        legs = q.min(axis=1) > 1e-6
        q, x = q[legs], x[legs]
        z, _ = fk_batch(client, "2rpr-pr", q, track=False)
        close = (np.abs(z - x[:, None, :]).max(axis=-1) < 1e-4).sum(axis=-1)
        assert np.all(close >= 2)
        n += len(q)
    assert n > 100


# ----------------------------------------------------------------------------- cusps


def _triple(z, p, tol=1e-3):
    """How many of the FK solutions ``z (m, k)`` lie within ``tol`` of pose ``p``."""
    d = np.abs(z[:, :2] - p[:2]).max(axis=-1)
    d = np.maximum(d, np.abs(np.angle(np.exp(1j * (z[:, 2].real - p[2])))) + np.abs(z[:, 2].imag))
    return int((d < tol).sum())


@pytest.mark.parametrize(
    "kind, body",
    [
        ("3rrr", {"fixed": "alpha1", "value": -1.5, "samples": 81}),
        (
            "3rpr",
            {
                "geometry": {"c3": 0.4, "d3": 0.8, "l3": 0.6, "beta": 0.9, "c2": 1.0},
                "fixed": "rho1",
                "value": 0.4,
            },
        ),
    ],
)
def test_cusps_are_triple_fk_solutions(client, kind, body):
    """At every returned cusp three FK solutions coincide (and no fourth)."""
    r = robots.get(kind)
    resp = client.post(f"{API}/{kind}/cusps", json=body)
    assert resp.status_code == 200, resp.text
    cusps = resp.json()["cusps"]
    assert len(cusps) >= 1
    q = np.array([[c[n] for n in r.joint_names] for c in cusps])
    z, _ = fk_batch(client, kind, q, track=False, geometry=body.get("geometry"))
    for row in z:
        # the triple point: the solution with the most neighbours within 1e-3
        counts = [_triple(row, s.real) for s in row if np.abs(s.imag).max() < 1e-3]
        assert max(counts) == 3, counts
