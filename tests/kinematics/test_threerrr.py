"""3RRR kinematics (thesis 7.3.3, eqs. 7.17-7.19): six assembly modes, eight working modes,
round trips on seeded random designs, singularity slices."""

import numpy as np

from kinematics import threerrr as K

THESIS = (np.full(3, 0.18), np.full(3, 0.22), 0.15, 0.5, 0.3, 0.3)


def random_design(rng):
    return (
        rng.uniform(0.12, 0.25, 3),
        rng.uniform(0.15, 0.3, 3),
        rng.uniform(0.08, 0.2),
        rng.uniform(0.4, 0.6),
        rng.uniform(0.2, 0.4),
        rng.uniform(0.2, 0.4),
    )


def random_poses(rng, n):
    return np.column_stack(
        [rng.uniform(0.0, 0.5, n), rng.uniform(-0.1, 0.4, n), rng.uniform(-np.pi, np.pi, n)]
    )


def residuals_7_17_to_7_19(g, alpha, pose):
    """The left-hand sides of (7.17)-(7.19) written out from the thesis, one line per leg,
    with theta_{2j-1}, theta_{2j} = cos alpha_j, sin alpha_j (7.13); complex-safe. Shares
    nothing with the module (which builds the same equations from its frame helpers)."""
    a, b, h, c2x, c3x, c3y = g
    x, y, phi = pose[..., 0], pose[..., 1], pose[..., 2]
    r = h / np.sqrt(3.0)
    a1, a2, a3 = alpha[..., 0], alpha[..., 1], alpha[..., 2]
    e1 = (x - a[0] * np.cos(a1) - r * np.cos(phi + np.pi / 6)) ** 2
    e1 = e1 + (y - a[0] * np.sin(a1) - r * np.sin(phi + np.pi / 6)) ** 2 - b[0] ** 2
    e2 = (x - c2x - a[1] * np.cos(a2) - r * np.cos(phi + 5 * np.pi / 6)) ** 2
    e2 = e2 + (y - a[1] * np.sin(a2) - r * np.sin(phi + 5 * np.pi / 6)) ** 2 - b[1] ** 2
    e3 = (x - c3x - a[2] * np.cos(a3) - r * np.cos(phi - np.pi / 2)) ** 2
    e3 = e3 + (y - c3y - a[2] * np.sin(a3) - r * np.sin(phi - np.pi / 2)) ** 2 - b[2] ** 2
    return np.stack([e1, e2, e3], axis=-1)


def test_module_residuals_are_the_thesis_equations():
    rng = np.random.default_rng(3)
    g = random_design(rng)
    alpha = rng.uniform(-np.pi, np.pi, (50, 3)) + 1j * rng.uniform(-0.1, 0.1, (50, 3))
    pose = random_poses(rng, 50)
    ref = residuals_7_17_to_7_19(g, alpha, pose)
    assert np.abs(ref).min() > 1e-6  # random joints: the equations are far from zero
    assert np.allclose(K.constraint_residuals(g, alpha, pose), ref, rtol=1e-12, atol=1e-12)


def test_ik_eight_working_modes_residuals():
    rng = np.random.default_rng(0)
    pose = random_poses(rng, 500)
    q = K.inverse(THESIS, pose)
    assert q.shape == (500, 8, 3)
    assert np.max(np.abs(residuals_7_17_to_7_19(THESIS, q, pose[:, None, :]))) < 1e-12
    real = np.all(np.abs(q.imag) <= 1e-12, axis=-1)
    # each leg reaches with both elbows or not at all: eight real modes or none
    assert set(np.unique(real.sum(axis=-1))) == {0, 8}


def test_fk_six_solutions_round_trip_on_random_designs():
    rng = np.random.default_rng(0)
    for _ in range(4):
        g = random_design(rng)
        pose = random_poses(rng, 400)
        q = K.inverse(g, pose)
        real = np.all(np.abs(q.imag) <= 1e-12, axis=-1)
        rows, modes = np.nonzero(real)
        alpha = q[rows, modes].real
        alpha0 = alpha.copy()
        f = K.forward(g, alpha)
        assert np.array_equal(alpha, alpha0)
        assert f.pose.shape == (len(alpha), 6, 3)
        assert np.max(np.abs(residuals_7_17_to_7_19(g, alpha[:, None, :], f.pose))) < 1e-9
        target = pose[rows]
        d = np.abs(f.pose[..., :2] - target[:, None, :2]).max(axis=-1)
        d = np.maximum(d, np.abs(np.angle(np.exp(1j * (f.pose[..., 2].real - target[:, None, 2])))))
        d += np.abs(f.pose[..., 2].imag)
        assert d.min(axis=-1).max() < 1e-8
        assert np.all(f.real.sum(axis=-1) % 2 == 0)


def test_slice_curves_singular():
    curves = K.slice_curves(THESIS, 0, 0.5, 91)
    kinds = {c[0] for c in curves}
    assert kinds == {"parallel", "serial"}
    for kind, q, p in curves:
        assert np.allclose(q[:, 0], 0.5)
        assert np.max(np.abs(residuals_7_17_to_7_19(THESIS, q, p))) < 1e-9
        if kind == "parallel":
            assert np.max(np.abs(K.det_parallel(THESIS, q, p))) < 1e-9
        else:
            assert np.max(np.min(np.abs(K.det_serial(THESIS, q, p)), axis=-1)) < 1e-6


def test_workspaces_nested():
    x, y, m0 = K.workspace_grid(THESIS, 0.0, 61)
    _, _, mr = K.workspace_grid(THESIS, None, 61)
    assert m0.any() and np.all(mr[m0]) and mr.sum() > m0.sum()
    lines = K.constant_orientation_singularities(THESIS, 0.0, 0, (x[0], x[-1], y[0], y[-1]), 81)
    for ln in lines:
        pose = np.column_stack([ln, np.zeros(len(ln))])
        q = K.inverse(THESIS, pose)[:, 0, :]
        ok = np.all(np.abs(q.imag) < 1e-9, axis=-1)
        assert np.max(np.abs(K.det_parallel(THESIS, q[ok].real, pose[ok]))) < 1e-9


def test_cusp_of_a_slice_is_a_triple_solution_and_encircling_it_changes_mode():
    from kinematics import tracking

    curves = K.slice_curves(THESIS, 0, -1.5, 81)
    qs, ps = K.cusps(THESIS, 0, -1.5, curves)
    assert len(qs) >= 1
    # every returned cusp is a triple solution; encircle the one near (2.906, -0.876)
    for q, p in zip(qs, ps, strict=True):
        d = np.sort(np.abs(K.forward(THESIS, q).pose - p).max(axis=-1))
        assert d[2] < 1e-3
    k = int(np.argmin(np.abs(qs[:, 1:] - [2.906, -0.876]).sum(axis=-1)))
    q_c, p_c = qs[k], ps[k]
    assert q_c[0] == -1.5
    # a triple FK solution at the cusp (three solutions within 1e-3 of the cusp pose)
    d = np.sort(np.abs(K.forward(THESIS, q_c).pose - p_c).max(axis=-1))
    assert d[2] < 1e-3 and d[3] > 1e-2
    assert abs(K.det_parallel(THESIS, q_c, p_c)) < 1e-9
    # a closed circle around it, started inside the cusp's wedge
    path = K.cusp_loop(THESIS, 0, q_c, 0.05, 3000)
    assert np.allclose(path[0], path[-1]) and np.allclose(path[:, 0], -1.5)
    assert np.allclose(np.linalg.norm(path[:, 1:] - q_c[1:], axis=-1), 0.05)
    f = K.forward(THESIS, path)
    order = tracking.track(tracking.features(f.pose, np.array([False, False, True])))
    steps = np.arange(len(path))
    moved = []
    for lab in range(6):
        idx = order[:, lab]
        if not f.real[steps, idx].all():
            continue
        pose = f.pose[steps, idx]
        others = np.abs(f.pose - pose[:, None, :]).max(axis=-1)
        others[steps, idx] = np.inf
        # never meets another solution (no singularity crossed) ...
        assert others.min() > 1e-3
        # ... and ends as a different assembly mode for the transitioning one
        if np.abs(pose[-1] - pose[0]).max() > 1e-2:
            moved.append(lab)
    assert len(moved) == 1


def test_cusp_check_needs_three_coincident_solutions():
    """The guard that keeps a converged Newton point only when it is a cusp: a double FK root
    (an ordinary singular point) is refused, a triple one accepted."""
    from kinematics._cusps import is_triple

    pose = np.array([0.1, 0.2, 0.3])
    far = pose + np.array([[0.5, 0.0, 0.0], [0.0, 0.4, 0.0], [0.0, 0.0, 1.0], [0.3, 0.3, 0.3]])
    double = np.vstack([pose, pose + 1e-5, far])
    triple = np.vstack([pose, pose + 1e-5, pose - 2e-4, far[:3]])
    assert not is_triple(double, pose) and is_triple(triple, pose)
    assert not is_triple(np.vstack([pose, pose, pose + 2e-3, far[:3]]), pose)


def test_the_cusp_refinement_stops_when_its_caller_cancels():
    """A checkpoint before each candidate's refinement: a requested stop ends the search
    before the first least-squares solve (it has candidates to refine)."""
    import pytest

    from kinematics.cancel import Cancelled, cancellable

    curves = K.slice_curves(THESIS, 0, -1.5, 81)
    refined: list[np.ndarray] = []
    with cancellable(lambda: True), pytest.raises(Cancelled):
        K.cusps(THESIS, 0, -1.5, curves, lambda q: refined.append(q) is None)
    assert len(refined) == 1  # the first candidate was reached, none refined past it
    assert len(K.cusps(THESIS, 0, -1.5, curves)[0]) >= 1
