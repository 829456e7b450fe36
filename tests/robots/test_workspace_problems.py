"""Default workspace problems (robots/_workspace.py) and the robots' overrides."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest

import robots
from kinematics import FieldError
from kinematics import workspace as W
from robots import FKSolutions, IKSolutions, JointSpec, Robot, WorkspaceSpec

L = (1.0, 0.8, 0.3)


@dataclass(frozen=True)
class ArmGeometry:
    q_max: float = 2.0


class PlanarArm(Robot):
    """A planar 3R serial arm (pose x, y, phi): the smallest robot with an orientation."""

    kind = "test-3r"
    name = "test arm"
    Geometry = ArmGeometry
    presets = {"default": ArmGeometry()}
    joint_names = ("q1", "q2", "q3")
    pose_names = ("x", "y", "phi")
    pose_angular = (False, False, True)

    def joint_specs(self, g: ArmGeometry) -> tuple[JointSpec, ...]:
        return tuple(JointSpec(n, -g.q_max, g.q_max, "rad") for n in self.joint_names)

    def fk(self, g: ArmGeometry, q: np.ndarray) -> FKSolutions:
        a = np.cumsum(q, axis=-1)
        x = L[0] * np.cos(a[..., 0]) + L[1] * np.cos(a[..., 1]) + L[2] * np.cos(a[..., 2])
        y = L[0] * np.sin(a[..., 0]) + L[1] * np.sin(a[..., 1]) + L[2] * np.sin(a[..., 2])
        pose = np.stack([x, y, a[..., 2]], -1)[..., None, :].astype(complex)
        shape = pose.shape[:-1]
        return FKSolutions(pose=pose, real=np.ones(shape, bool), multiplicity=np.ones(shape, int))

    def ik(self, g: ArmGeometry, x: np.ndarray) -> IKSolutions:
        wx = x[..., 0] - L[2] * np.cos(x[..., 2])
        wy = x[..., 1] - L[2] * np.sin(x[..., 2])
        c2 = (wx**2 + wy**2 - L[0] ** 2 - L[1] ** 2) / (2 * L[0] * L[1])
        real = np.abs(c2) <= 1
        sols = []
        for sign in (1.0, -1.0):
            q2 = sign * np.arccos(np.clip(c2, -1, 1))
            q1 = np.arctan2(wy, wx) - np.arctan2(L[1] * np.sin(q2), L[0] + L[1] * np.cos(q2))
            q3 = np.angle(np.exp(1j * (x[..., 2] - q1 - q2)))
            sols.append(np.stack([np.angle(np.exp(1j * q1)), q2, q3], -1))
        qj = np.stack(sols, -2)
        rr = np.stack([real, real], -1)
        return IKSolutions(joints=qj.astype(complex), real=rr, within_limits=self.within_limits(g, qj) & rr)

    def singularities(self, g: ArmGeometry, **options: Any) -> list:
        return []

    def scene(self, g: ArmGeometry, q: np.ndarray, x: np.ndarray) -> list:
        return []

    def collides(self, g: ArmGeometry, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        return np.real(x[..., 0]) < -0.5  # a wall at x = -0.5


ARM = PlanarArm()
G = ARM.default_geometry
BOX2 = ((-2.2, -2.2), (2.2, 2.2))


def test_axes_and_reachable_map() -> None:
    assert ARM.workspace_axes() == ("x", "y")
    assert robots.get("2rpr-pr").workspace_axes() == ("phi", "y")
    q = np.random.default_rng(0).uniform(-2, 2, (500, 3))
    q0 = q.copy()
    pts, ok = ARM.workspace_map(G, q)
    np.testing.assert_array_equal(q, q0)
    assert pts.shape == (500, 1, 2) and ok.shape == (500, 1)
    np.testing.assert_array_equal(ok[:, 0], pts[:, 0, 0] >= -0.5)  # the wall (collides)
    _, free = ARM.workspace_map(G, q, collisions=False)
    assert free.all()


def test_constant_orientation_inequalities_and_solve_agree() -> None:
    grid = W.grid_from(*BOX2, [44, 44])
    orient = {"phi": 0.7}
    narrow = ARM.workspace_problem(G, WorkspaceSpec("constant-orientation", orient, tolerance=0.02))
    solve = ARM.workspace_problem(
        G, WorkspaceSpec("constant-orientation", orient, constraint="solve", box_lo=BOX2[0], box_hi=BOX2[1])
    )
    assert solve.space.names == ("x", "y")
    a = W.gaussian_growth(narrow, grid, W.GGParams(seeds=100, Nc=4), seed=0)
    b = W.gaussian_growth(solve, grid, W.GGParams(seeds=100, Nc=4), seed=0)
    assert a.status == b.status == "done"
    # the narrow band (6.5.2.1) approximates the exact one (6.5.2.2)
    inter = (a.occupied & b.occupied).sum()
    assert inter > 0.9 * b.cells_reached and inter > 0.9 * a.cells_reached
    # solved points have the orientation exactly: the IK gives joints whose phi = 0.7
    sol = ARM.ik(G, np.concatenate([b.points[:50], np.full((50, 1), 0.7)], 1))
    assert np.all(np.any(sol.within_limits, axis=1))
    assert np.all(b.points[:, 0] >= -0.5 - 1e-9)  # collisions honoured by the IK map too


@pytest.mark.parametrize(
    ("spec", "field"),
    [
        (WorkspaceSpec("constant-orientation", None), "orientation"),
        (WorkspaceSpec("constant-orientation", {"psi": 1.0}), "orientation.phi"),
        (WorkspaceSpec("constant-orientation", {"phi": 1.0, "psi": 1.0}), "orientation.psi"),
        (WorkspaceSpec("constant-orientation", {"phi": float("nan")}), "orientation.phi"),
        (WorkspaceSpec("constant-orientation", {"phi": 1.0}, tolerance=-1), "tolerance"),
        (WorkspaceSpec("constant-orientation", {"phi": 1.0}, constraint="solve"), "box"),
        (WorkspaceSpec("reachable", {"phi": 1.0}), "orientation"),
        (WorkspaceSpec("sideways"), "type"),  # type: ignore[arg-type]
        (WorkspaceSpec(coordinates="intermediate"), "coordinates"),
    ],
)
def test_bad_specs(spec: WorkspaceSpec, field: str) -> None:
    with pytest.raises(FieldError) as e:
        ARM.workspace_problem(G, spec)
    assert e.value.field == field


def test_2rpr_pr_has_no_orientation_outside_its_axes() -> None:
    r = robots.get("2rpr-pr")
    with pytest.raises(FieldError) as e:
        r.workspace_problem(r.default_geometry, WorkspaceSpec("constant-orientation", {}))
    assert e.value.field == "type"


@pytest.mark.parametrize("kind", sorted(robots.REGISTRY))
def test_every_registered_robot_has_a_reachable_workspace(kind: str) -> None:
    """The default (or overridden) problem runs for every robot and yields valid points (or
    refuses with a FieldError, which the REST layer reports as a 422 at submission)."""
    r = robots.get(kind)
    g = r.default_geometry
    prob = r.workspace_problem(g, WorkspaceSpec())
    q = prob.space.sample(np.random.default_rng(0), 64)
    try:
        pts, ok = prob.map(q)
    except FieldError as e:  # a robot may refuse joint sampling (Stewart: FK too slow)
        assert e.field == "constraint" and kind == "stewart"
        return
    assert pts.shape[0] == 64 and pts.shape[2] == len(prob.axes)
    assert ok.any(), kind
    assert np.all(np.isfinite(pts[ok]))


def test_hyrecro_problems() -> None:
    r = robots.get("hyrecro")
    g = r.geometry({"b": 4, "p": 4, "h": 16, "t": 15.6, "rho0": 19, "drho": 6})
    inter = r.workspace_problem(g, WorkspaceSpec(coordinates="intermediate"))
    assert inter.space.names[:2] == ("phi1A", "phi2A") and inter.space.periodic.tolist()[-2:] == [True, True]
    Rz = [[0, -1, 0, 0], [1, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
    planar = r.workspace_problem(g, WorkspaceSpec("constant-orientation", {"T": Rz}, constraint="solve"))
    assert inter.axes == ("T14", "T24", "T34")
    assert planar.axes == ("T14", "T24") and planar.space.n == 7
    with pytest.raises(FieldError) as e:
        r.workspace_problem(g, WorkspaceSpec("constant-orientation", {"T": np.eye(4).tolist()}))
    assert e.value.field == "orientation.T"
