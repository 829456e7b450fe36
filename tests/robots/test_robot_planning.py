"""Path planning of the robots that declare it (thesis 4.4.6, figs. 4.12-4.13; 3.2, 3.4.2).

Every A* path is checked here independently of the planner: the FK is tracked along the
returned joints (thesis 3.2.1) from the start's solution, and the tracked solution must stay
real, keep one sign of det J_pose with |det J_pose| >= clearance, and end at the goal.
"""

import numpy as np
import pytest

import robots
from kinematics import FieldError
from kinematics import planning as P
from robots import EndpointSpec, PlanningRobot

#: (kind, preset, start joints, start mode, goal joints, goal mode): pairs whose straight
#: joint-space segment leaves the assemblable region (fig. 4.12a-g on the 5R)
CASES = [
    ("5r", "equal-links", [0.27410391, 2.73364066], 0, [1.98456641, -3.12438615], 0),
    (
        "3rrr",
        "thesis-7.3.3",
        [-0.374621385, 2.85627631, -6.54621907e-04],
        2,
        [-0.46980241, 0.7553234, 3.11078309],
        2,
    ),
    (
        "delta",
        "short-forearm",
        [-1.01766177, 0.0359162, -0.81389753],
        0,
        [0.88914888, -0.23467092, 1.03761311],
        0,
    ),
]
IDS = [c[0] for c in CASES]


def _ends(kind, start, ms, goal, mg):
    return (
        EndpointSpec(joints=np.array(start), assembly_mode=ms),
        EndpointSpec(joints=np.array(goal), assembly_mode=mg),
    )


def track(robot, g, q, solution):
    """Pose, realness and det J_pose of FK solution ``solution`` of ``q[0]`` tracked along
    the joints ``q (k, n)``."""
    fk = robot.fk(g, q)
    idx = robot.track(fk)[:, solution]
    steps = np.arange(len(q))
    pose = fk.pose[steps, idx]
    real = fk.real[steps, idx]
    det = robot.parallel_det(g, q, np.real(pose))
    return pose, real, det, fk


def test_the_planning_robots_declare_it():
    kinds = {k for k, r in robots.REGISTRY.items() if isinstance(r, PlanningRobot)}
    assert kinds == {"5r", "3rpr", "3rrr", "delta"}


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_naive_path_breaks_and_astar_stays_feasible(case):
    kind, preset, start, ms, goal, mg = case
    r = robots.get(kind)
    g = r.presets[preset]
    s, e = _ends(kind, start, ms, goal, mg)
    naive = r.plan(g, s, e, planner="naive")
    # fig. 4.13-left: the straight segment crosses the region where no FK solution is real
    fk = r.fk(g, naive.joints)
    broken = ~fk.real.any(axis=-1)
    assert broken.mean() > 0.05 and naive.unassemblable_fraction == pytest.approx(broken.mean())
    assert not naive.feasible and "cannot be assembled" in naive.reason
    assert np.allclose(naive.joints[0], start) and np.allclose(naive.joints[-1], goal)

    res = r.plan(g, s, e, planner="astar")
    assert res.feasible and res.reason is None and res.nodes_expanded > 0
    q = res.joints
    assert np.allclose(q[0], start)
    wrapped = r.wrap_joints(g, q)
    assert np.allclose(r.wrap_joints(g, q[-1]), r.wrap_joints(g, np.array(goal)))
    assert r.within_limits(g, wrapped).all()
    # fig. 4.13-right: independently tracked FK stays real, in one mode, above the clearance
    step = np.max(np.linalg.norm(np.diff(q, axis=0), axis=-1))
    lo, hi = r.joint_limits(g)
    assert step < 0.02 * np.max(hi - lo)
    pose, real, det, fk = track(r, g, q, ms)
    assert real.all() and fk.real.any(axis=-1).all()
    assert np.all(np.sign(det) == np.sign(det[0]))
    assert np.min(np.abs(det)) >= res.clearance
    assert res.min_det == pytest.approx(np.min(np.abs(det)), rel=1e-6)
    assert np.allclose(np.real(pose[-1]), res.goal.pose, atol=1e-6)
    assert res.length == pytest.approx(P.path_length(q))
    # string-pulled: shorter than the lattice staircase it came from
    assert res.length < 0.97 * res.raw_length


@pytest.mark.parametrize(("clearance", "shortest"), [(0.02, True), (0.75, False)])
def test_the_smoothed_5r_path_is_feasible_at_a_fine_resolution_and_shorter(clearance, shortest):
    """Fig. 4.12's example: the string-pulled A* path, resampled 4 times finer than its own
    check (12 samples per lattice cell), keeps the start's mode, |det J| >= clearance and
    the limits everywhere, and is shorter than the unsmoothed lattice path. With the
    default clearance it is the straight segment across the torus seam (the naive planner
    goes the other way round, through the unassemblable region); with clearance 0.75 that
    segment comes too close to the singularity and the path bends."""
    kind, preset, start, ms, goal, mg = CASES[0]
    r = robots.get(kind)
    g = r.presets[preset]
    s, e = _ends(kind, start, ms, goal, mg)
    raw = r.plan(g, s, e, smooth=False, clearance=clearance)
    res = r.plan(g, s, e, clearance=clearance)
    assert raw.feasible and res.feasible
    assert raw.raw_length == pytest.approx(raw.length) and res.raw_length == pytest.approx(raw.length)
    assert res.length < raw.length - 0.1  # 1.92 -> 1.76 (1.78) rad
    # the lower bound: the shortest segment on the torus
    chord = np.linalg.norm(np.angle(np.exp(1j * (np.array(goal) - np.array(start)))))
    assert res.length == pytest.approx(chord) if shortest else res.length > chord + 0.01
    lo, hi = r.joint_limits(g)
    fine = P.densify(res.joints, (hi - lo).min() / r.planning_grid / 12)
    pose, real, det, fk = track(r, g, fine, ms)
    assert real.all() and np.all(np.sign(det) == np.sign(res.start.det))
    assert np.min(np.abs(det)) >= clearance - 1e-9
    assert r.within_limits(g, r.wrap_joints(g, fine)).all()
    assert np.allclose(np.real(pose[-1]), res.goal.pose, atol=1e-6)

    # fewer corners: the staircase turns at most lattice steps, the pulled path at a few
    def corners(q: np.ndarray) -> int:
        d = np.diff(q, axis=0)
        d = d[np.linalg.norm(d, axis=-1) > 1e-12]
        u = d / np.linalg.norm(d, axis=-1, keepdims=True)
        return int(np.sum(np.sum(u[1:] * u[:-1], axis=-1) < 1 - 1e-9))

    assert corners(res.joints) < corners(raw.joints) / 3


def test_5r_mode_is_the_sign_of_det_and_the_other_mode_is_refused():
    r = robots.get("5r")
    g = r.default_geometry
    start, goal = np.array([0.27410391, 2.73364066]), np.array([1.98456641, -3.12438615])
    res = r.plan(g, EndpointSpec(joints=start, assembly_mode=0), EndpointSpec(joints=goal, assembly_mode=1))
    assert not res.feasible and res.joints.shape == (0, 2)
    assert "another assembly mode's region" in res.reason
    assert res.start.det > 0 > res.goal.det
    # a pose outside the workspace
    out = r.plan(g, EndpointSpec(joints=start, assembly_mode=0), EndpointSpec(pose=np.array([5.0, 0.0])))
    assert not out.feasible and "outside the workspace" in out.reason


def test_5r_poses_as_endpoints_and_joint_limits_of_the_torus():
    r = robots.get("5r")
    g = r.default_geometry
    qs, qg = np.array([0.27410391, 2.73364066]), np.array([1.98456641, -3.12438615])
    xs, xg = r.fk(g, qs).pose[0].real, r.fk(g, qg).pose[0].real

    def working_mode(x, q):
        d = np.abs(np.angle(np.exp(1j * (r.ik(g, x).joints.real - q)))).max(axis=-1)
        return int(np.argmin(d))

    ws, wg = working_mode(xs, qs), working_mode(xg, qg)
    res = r.plan(g, EndpointSpec(pose=xs, working_mode=ws), EndpointSpec(pose=xg, working_mode=wg))
    assert res.feasible and res.start.solution == res.goal.solution == 0
    assert np.allclose(res.pose[0], xs) and np.allclose(res.pose[-1], xg, atol=1e-9)
    # the working mode the goal inherits from the start is another preimage: the FK mode of
    # that preimage has the other det sign, so the planner says why it cannot go there
    other = r.plan(g, EndpointSpec(pose=xs, working_mode=ws), EndpointSpec(pose=xg))
    assert other.goal.solution == 1 and "another assembly mode's region" in other.reason


def test_clearance_is_kept():
    r = robots.get("5r")
    g = r.default_geometry
    s, e = _ends("5r", [0.27410391, 2.73364066], 0, [1.98456641, -3.12438615], 0)
    small = r.plan(g, s, e, clearance=0.05)
    large = r.plan(g, s, e, clearance=0.75)
    assert small.feasible and large.feasible
    assert large.min_det >= 0.75 > small.min_det
    assert large.length >= small.length - 1e-9
    too_large = r.plan(g, s, e, clearance=0.99)
    assert abs(too_large.start.det) < 0.99 and not too_large.feasible
    assert "within the clearance" in too_large.reason


@pytest.mark.parametrize(
    ("kind", "geometry", "q0", "a", "b", "cusp"),
    [
        # general 3RPR of fig. 3.14a, slice rho1 = 0.4 (the cusps of test_threerpr)
        (
            "3rpr",
            {"c2": 1.0, "c3": 0.4, "d3": 0.8, "l2": 0.7, "l3": 0.6, "beta": 0.9},
            [0.4, 1.32524712, 1.46391035],
            3,
            2,
            [0.4, 1.37287783, 1.52818566],
        ),
        # thesis 3RRR, slice alpha1 = 0
        ("3rrr", {}, [0.0, 2.77950245, -0.78917059], 0, 4, [0.0, 2.5769026, -1.01042453]),
    ],
    ids=["3rpr", "3rrr"],
)
def test_nonsingular_mode_change_around_a_cusp(kind, geometry, q0, a, b, cusp):
    r = robots.get(kind)
    g = r.geometry(geometry)
    q0 = np.array(q0)
    s, e = EndpointSpec(joints=q0, assembly_mode=a), EndpointSpec(joints=q0, assembly_mode=b)
    refused = r.plan(g, s, e)
    assert not refused.feasible and "nonsingular" in refused.reason
    res = r.plan(g, s, e, allow_mode_change="nonsingular")
    assert res.feasible and res.mode_changed and res.fixed == r.joint_names[0]
    q = res.joints
    assert np.allclose(q[:, 0], q0[0])  # planned in the slice
    pose, real, det, fk = track(r, g, q, a)
    # the tracked solution never meets a singularity ...
    assert real.all() and np.min(np.abs(det)) >= res.clearance
    assert np.all(np.sign(det) == np.sign(det[0]))
    # ... and comes back to the same joints as the goal's solution, not the start's
    end = np.real(pose[-1])
    assert np.allclose(end, np.real(fk.pose[-1, b]), atol=1e-6)
    assert not np.allclose(end, np.real(fk.pose[-1, a]), atol=1e-3)
    # the encircled cusp is reported, and the closed path winds around it
    assert res.cusps.shape == (1, 3) and np.allclose(res.cusps[0], cusp, atol=1e-6)
    assert res.length < res.raw_length  # string-pulled, still around the cusp
    assert P.winding_number(q[:, 1:], np.array(cusp)[1:]) != 0


def test_bad_options_name_the_field():
    r = robots.get("5r")
    g = r.default_geometry
    s, e = _ends("5r", [0.3, 2.7], 0, [2.0, -3.1], 0)
    for kwargs, field in [
        ({"planner": "dijkstra"}, "planner"),
        ({"grid": 4}, "grid"),
        ({"grid": 1.5}, "grid"),
        ({"clearance": -0.1}, "clearance"),
        ({"clearance": float("nan")}, "clearance"),
        ({"allow_mode_change": "nonsingular"}, "allow_mode_change"),
        ({"fixed": "theta1"}, "fixed"),
    ]:
        with pytest.raises(FieldError) as info:
            r.plan(g, s, e, **kwargs)
        assert info.value.field == field, kwargs
    with pytest.raises(FieldError) as info:
        r.parse_endpoint({"joints": {"theta1": 0.1, "theta2": 0.2}, "pose": {"x": 0, "y": 1}}, "goal")
    assert info.value.field == "goal"
    with pytest.raises(FieldError) as info:
        r.parse_endpoint({"joints": {"theta1": 0.1}}, "start")
    assert info.value.field == "start.joints.theta2"
    with pytest.raises(FieldError) as info:
        r.plan(g, EndpointSpec(joints=np.array([0.0, np.pi]), assembly_mode=5), e)
    assert info.value.field == "start.assembly_mode"


def test_3_joint_slice_needs_a_shared_value():
    r = robots.get("3rrr")
    g = r.default_geometry
    s = EndpointSpec(joints=np.array([0.0, 2.7795, -0.7892]))
    e = EndpointSpec(joints=np.array([0.1, 2.7, -0.8]))
    with pytest.raises(FieldError) as info:
        r.plan(g, s, e, allow_mode_change="nonsingular")
    assert info.value.field == "fixed"
    with pytest.raises(FieldError) as info:
        r.plan(g, s, e, fixed="alpha1")
    assert info.value.field == "goal"


def test_inputs_are_not_mutated():
    r = robots.get("5r")
    g = r.default_geometry
    qs, qg = np.array([0.27410391, 2.73364066]), np.array([1.98456641, -3.12438615])
    keep = qs.copy(), qg.copy()
    r.plan(g, EndpointSpec(joints=qs, assembly_mode=0), EndpointSpec(joints=qg, assembly_mode=0))
    assert np.array_equal(qs, keep[0]) and np.array_equal(qg, keep[1])


def test_5r_task_plane_pick_is_the_ik_nearest_the_reference():
    r = robots.get("5r")
    g = r.default_geometry
    q_ref = np.array([0.27410391, 2.73364066])
    x_ref = np.real(r.fk(g, q_ref).pose[0])
    target = np.array([0.3 * x_ref[0] + 0.1, 0.5 * x_ref[1] + 0.2])
    # a ray from above, slanted, through the task-plane point (target, 0)
    d = np.array([0.2, -0.3, -1.0])
    origin = np.array([target[0], target[1], 0.0]) - 5.0 * d
    hit = r.task_plane_point(g, origin, d, x_ref)
    assert np.allclose(hit, [target[0], target[1], 0.0], atol=1e-12)
    assert r.task_plane_point(g, origin, -d, x_ref) is None  # pointing away from the plane
    assert r.task_plane_point(g, origin, np.array([1.0, 0.0, 0.0]), x_ref) is None
    end = r.endpoint_at_point(g, hit, q_ref, x_ref)
    ik = r.ik(g, target)
    sols = np.real(ik.joints[ik.within_limits])
    gap = np.abs(np.angle(np.exp(1j * (sols - q_ref)))).max(axis=-1)
    assert np.allclose(end.joints, sols[np.argmin(gap)]) and np.sort(gap)[1] > np.min(gap)
    # the assembly mode is the FK solution at the clicked point, not the reference's
    fk = r.fk(g, end.joints)
    assert np.allclose(np.real(fk.pose[end.solution]), target, atol=1e-9)
    assert np.allclose(end.pose, target, atol=1e-9)
    assert not np.allclose(np.real(fk.pose[1 - end.solution]), target, atol=1e-3)
    assert r.endpoint_at_point(g, np.array([50.0, 50.0, 0.0]), q_ref, x_ref) is None  # out of reach


def test_delta_pick_plane_moves_the_end_effector_at_its_height():
    """The Delta translates in x, y, z: a click on the horizontal pick plane through the end
    effector keeps its height z and moves it to the clicked (x, y); the IK in the reference's
    working mode puts it there, inside the joint limits, and A* plans to it on the whole
    3-joint lattice."""
    r = robots.get("delta")
    g = r.default_geometry
    q_ref = r.home(g)
    fk = r.fk(g, q_ref)
    mode = int(np.flatnonzero(fk.real)[0])
    x_ref = np.real(fk.pose[mode])
    z = float(r.ee_frame(g, x_ref)[0][2])
    d = np.array([0.1, 0.2, -1.0])
    target = np.array([0.05, -0.03, z])
    hit = r.task_plane_point(g, target - 2.0 * d, d, x_ref)
    assert np.allclose(hit, target, atol=1e-12)
    assert r.task_plane_point(g, target - 2.0 * d, -d, x_ref) is None
    end = r.endpoint_at_point(g, hit, q_ref, x_ref)
    assert end is not None
    assert np.allclose(r.ee_frame(g, np.real(r.fk(g, end.joints).pose[end.solution]))[0], target, atol=1e-9)
    lo, hi = r.joint_limits(g)
    assert np.all((end.joints >= lo) & (end.joints <= hi))
    # the working mode nearest the reference, of the IK solutions inside the limits
    ik = r.ik(g, end.pose)
    sols = np.real(ik.joints[ik.within_limits])
    assert np.allclose(end.joints, sols[np.argmin(np.abs(sols - q_ref).max(axis=-1))])
    start = EndpointSpec(joints=q_ref, assembly_mode=mode)
    res = r.plan(g, start, EndpointSpec(joints=end.joints, assembly_mode=end.solution))
    assert res.feasible and res.min_det >= res.clearance
    assert np.allclose(res.joints[0], q_ref) and np.allclose(res.joints[-1], end.joints)
    assert r.endpoint_at_point(g, np.array([5.0, 5.0, z]), q_ref, x_ref) is None  # out of reach


@pytest.mark.parametrize(("kind", "fixed", "offset"), [("3rrr", 0, (0.02, -0.01)), ("3rpr", 1, (0.1, -0.1))])
def test_slice_task_plane_pick_keeps_the_fixed_joint(kind, fixed, offset):
    r = robots.get(kind)
    g = r.default_geometry
    q_ref = r.home(g)
    fk = r.fk(g, q_ref)
    x_ref = np.real(fk.pose[np.flatnonzero(fk.real)[0]])
    point = np.array([x_ref[0] + offset[0], x_ref[1] + offset[1], 0.0])
    end = r.endpoint_in_slice(g, point, fixed, q_ref, x_ref)
    # on the slice, at the clicked point, turned (the reference orientation is off the slice)
    assert end.joints[fixed] == q_ref[fixed]
    assert np.allclose(end.pose[:2], point[:2], atol=1e-9)
    assert abs(end.pose[2] - x_ref[2]) > 1e-3
    fk_end = r.fk(g, end.joints)
    assert np.allclose(np.real(fk_end.pose[end.solution]), end.pose, atol=1e-8)
    # the IK at the reference orientation would leave the slice
    off = r.endpoint_at_point(g, point, q_ref, x_ref)
    assert abs(off.joints[fixed] - q_ref[fixed]) > 1e-3
    # the least turn: no orientation nearer the reference's keeps the joint (a dense sweep)
    turn = abs(end.pose[2] - x_ref[2])
    phis = x_ref[2] + np.linspace(-turn, turn, 2001)[1:-1]
    x = np.repeat(end.pose[None, :], len(phis), axis=0)
    x[:, 2] = phis
    ik = r.ik(g, x)
    h = np.real(ik.joints[..., fixed]) - q_ref[fixed]
    h = np.angle(np.exp(1j * h)) if r.unbounded_joints(g)[fixed] else h
    ok = ik.within_limits[:-1] & ik.within_limits[1:]
    assert not np.any(ok & (np.sign(h[:-1]) != np.sign(h[1:])) & (np.abs(np.diff(h, axis=0)) < 1.0))
    # a point no orientation reaches on the slice
    assert r.endpoint_in_slice(g, np.array([50.0, 50.0, 0.0]), fixed, q_ref, x_ref) is None
    # a slice plan to the picked goal is accepted (the fixed joint is shared exactly)
    name = r.joint_names[fixed]
    s = EndpointSpec(joints=q_ref, assembly_mode=int(np.flatnonzero(fk.real)[0]))
    res = r.plan(g, s, EndpointSpec(joints=end.joints, assembly_mode=end.solution), fixed=name)
    assert res.fixed == name
