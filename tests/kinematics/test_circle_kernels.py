"""The compiled Newton polish of the three-circle FK against its numpy reference."""

import numpy as np

from kinematics import threerpr as K

GENERAL = (1.0, 0.4, 0.8, 0.7, 0.6, 0.9)


def test_the_compiled_newton_matches_the_numpy_reference() -> None:
    rng = np.random.default_rng(0)
    rho = rng.uniform(0.3, 1.5, (400, 3))
    base, plat = K.base_points(GENERAL), K.platform_points(GENERAL)
    # complex starting poses of every kind: near solutions, far from them, on the real line
    pose = rng.normal(size=(400, 6, 3)) + 1j * rng.normal(size=(400, 6, 3)) * 0.3
    pose[::7] = pose[::7].real + 0j
    keep = pose.copy()
    fast = K._newton(base, rho, plat, pose, 2)
    ref = K._newton_reference(base, rho, plat, pose, 2)
    assert np.array_equal(pose, keep)  # the input is not modified
    assert np.max(np.abs(fast - ref)) < 1e-10 * np.max(np.abs(ref))
    assert np.mean(np.abs(fast - pose) > 1e-12) > 0.5  # most poses moved: the steps were taken
    # a per-element base (the 3RRR's elbows) broadcasts like the reference
    elbows = base + rng.normal(scale=0.05, size=(400, 3, 2))
    assert np.allclose(K._newton(elbows, rho, plat, pose, 3), K._newton_reference(elbows, rho, plat, pose, 3))


def test_polished_fk_solutions_satisfy_the_circle_equations() -> None:
    rho = np.array([[0.9, 1.1, 0.8], [0.6, 0.7, 1.2]])
    f = K.forward_general(GENERAL, rho)
    res = np.abs(K.constraint_residuals(GENERAL, rho[:, None, :], f.pose))
    assert f.real.any() and np.max(res[f.real]) < 1e-10
