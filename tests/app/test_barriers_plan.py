"""Barrier plans (app.barriers): validation naming the field, the run, JSON and exports."""

from __future__ import annotations

import io

import numpy as np
import pytest

from app.barriers import (
    BarrierOutcome,
    barrier_json,
    export_barriers,
    lab_body,
    plan_barriers,
    run_barrier_plan,
)
from kinematics import FieldError
from kinematics.barriers.hyrecro import BranchBarrierResult, barriers_from_masks

GRID = {"min": [0.15, -0.05], "max": [0.35, 0.15], "counts": [6, 5]}


@pytest.mark.parametrize(
    ("kind", "body", "field"),
    [
        ("3rrr", {}, "grid"),
        ("3rrr", {"grid": {"min": [0, 0], "max": [1], "counts": [5, 5]}}, "grid.max"),
        ("3rrr", {"grid": {"min": [0, 0], "max": [1, 1], "counts": [401, 5]}}, "grid.counts[0]"),
        ("3rrr", {"grid": {"min": [0, 0], "max": [1, 1], "counts": [400, 401]}}, "grid.counts[1]"),
        ("3rrr", {"grid": {"min": [0, 1], "max": [1, 1], "counts": [5, 5]}}, "grid.max[1]"),
        ("3rrr", {"grid": {"min": [0, "a"], "max": [1, 1], "counts": [5, 5]}}, "grid.min[1]"),
        ("3rrr", {"grid": GRID, "n_s": 2}, "n_s"),
        ("3rrr", {"grid": GRID, "n_s": 10**6}, "n_s"),
        ("3rrr", {"grid": GRID, "sigma_m": 0.5}, "sigma_m"),
        ("3rrr", {"grid": GRID, "sigma_c": float("nan")}, "sigma_c"),
        ("3rrr", {"grid": GRID, "collisions": "yes"}, "collisions"),
        ("3rrr", {"grid": GRID, "fixed": {"x": 0.3}}, "fixed.x"),
        ("stewart", {"grid": GRID, "fixed": {"alpha": 1e9}}, "fixed.alpha"),
        ("hyrecro", {"grid": GRID, "orientation": "tilted"}, "orientation"),
        ("hyrecro", {"grid": GRID, "n_a": 0}, "n_a"),
        ("3rrr", {"grid": GRID, "time_budget_s": 0}, "time_budget_s"),
        ("3rrr", {"grid": GRID, "time_budget_s": 1e6}, "time_budget_s"),
        ("5r", {"grid": GRID}, "kind"),
        # a parameter of the other analysis, whatever its value, was ignored (accepted)
        ("3rrr", {"grid": GRID, "seed": 10**30}, "seed"),
        ("stewart", {"grid": GRID, "n_a": 10**9}, "n_a"),
        ("3rrr", {"grid": GRID, "orientation": "same"}, "orientation"),
        ("hyrecro", {"grid": GRID, "n_s": 10**9}, "n_s"),
        ("hyrecro", {"grid": GRID, "sigma_c": 1e308}, "sigma_c"),
        ("hyrecro", {"grid": GRID, "sigma_m": 1e-320}, "sigma_m"),
        ("hyrecro", {"grid": GRID, "r": 10**30}, "r"),
        ("hyrecro", {"grid": GRID, "fixed": {"x": 0.3}}, "fixed"),
    ],
)
def test_bad_bodies_name_the_field(kind, body, field):
    with pytest.raises(FieldError) as exc:
        plan_barriers(kind, body)
    assert exc.value.field == field


def test_the_lab_bodies_are_accepted():
    """The lab sends each analysis only its own parameters (n_s, or n_a for the HyReCRo)."""
    for kind in ("stewart", "3rrr", "hyrecro"):
        assert plan_barriers(kind, lab_body(kind, 6, False)).kind == kind


def test_3rrr_plan_runs_and_exports():
    plan = plan_barriers("3rrr", {"grid": GRID, "n_s": 80})
    out = run_barrier_plan(plan)
    r = out.result
    j = plan.result_json(out)
    assert j["stopped"] == "complete" and plan.fraction(out) == 1.0
    assert j["axes"] == ["x", "y"] and j["complete"] and j["rows_done"] == 6
    manifolds = np.array(j["manifolds"])
    assert manifolds.shape == (6, 5) and manifolds.min() >= 2  # the box lies inside the workspace
    assert j["workspace_nodes"] == 30 and j["boundary_points"] == 0
    assert "branches" not in j and "branches" not in j["barriers"]  # the HyReCRo's only
    pts, fb = np.array(j["barriers"]["point"]), np.array(j["barriers"]["forbidden"])
    assert len(pts) == j["interior_points"]
    if len(fb):
        assert np.allclose(np.linalg.norm(fb, axis=1), 1.0)
    data, media = export_barriers(r, plan, "npz")
    z = np.load(io.BytesIO(data))
    assert np.array_equal(z["manifolds"], manifolds) and z["point"].shape == pts.shape
    text = export_barriers(r, plan, "csv")[0].decode().splitlines()
    assert text[0] == "x,y,dx,dy,interior" and len(text) == 1 + len(pts)
    with pytest.raises(FieldError) as exc:
        export_barriers(r, plan, "ply")
    assert exc.value.field == "format"


def test_cancel_returns_the_strips_done(tmp_path):
    plan = plan_barriers(
        "3rrr", {"grid": {"min": [0.1, -0.1], "max": [0.4, 0.2], "counts": [32, 4]}, "n_s": 40}
    )
    calls = {"n": 0}

    def cancel() -> bool:
        calls["n"] += 1
        return calls["n"] > 3

    out = run_barrier_plan(plan, cancel=cancel)
    r = out.result
    assert r.done.sum() == 6 and r.done[:6].all()  # three strips of two rows
    j = plan.result_json(out)
    assert not j["complete"] and j["rows_done"] == 6 and j["stopped"] == "cancelled"
    assert plan.fraction(out) == 6 / 32
    # the codec round-trips a partial result
    path = tmp_path / "r.npz"
    plan.codec.save(out, path)
    back = plan.codec.load(path)
    assert back.stopped == "cancelled" and np.array_equal(back.result.counts, r.counts)
    assert np.array_equal(back.result.barriers.direction, r.barriers.direction)


def test_hyrecro_plan_counts_branches():
    body = {
        "grid": {"min": [-40, -10], "max": [40, 10], "counts": [5, 3]},
        "n_a": 2000,
        "geometry": {"drho": 7.5},
    }
    plan = plan_barriers("hyrecro", body)
    out = run_barrier_plan(plan)
    m = np.array(barrier_json(out.result, plan)["manifolds"])
    # foot B at x = -40, 40 by one branch each (7.4.2, fig. 7.17); on foot A (x = 0) by none
    assert m[0, 1] == 1 and m[4, 1] == 1 and m[2, 1] == 0
    # the branch workspaces are kept (7.4.1): in the JSON, the exports and the stored result
    r = out.result
    j = plan.result_json(out)
    assert j["branches"]["sigma"] == [[0, -1], [0, 1]]
    ws = np.array(j["branches"]["workspace"])
    assert ws.shape == (2, 5, 3) and np.array_equal(ws.sum(axis=0), m)
    assert ws[1, 4, 1] and not ws[0, 4, 1] and ws[0, 0, 1] and not ws[1, 0, 1]
    assert j["branches"]["nodes"] == ws.sum(axis=(1, 2)).tolist()
    blocked = np.array(j["barriers"]["branches"], dtype=bool)
    assert blocked.shape == (len(j["barriers"]["point"]), 2) and blocked.any(axis=1).all()
    z = np.load(io.BytesIO(export_barriers(r, plan, "npz")[0]))
    assert np.array_equal(z["branch_masks"], np.moveaxis(ws, 0, -1))
    assert z["branch_sigma"].tolist() == [[0, -1], [0, 1]] and np.array_equal(z["blocked"], blocked)
    text = export_barriers(r, plan, "csv")[0].decode().splitlines()
    assert text[0] == "px,py,dpx,dpy,interior,blocks_0_-1,blocks_0_1" and len(text) == 1 + len(blocked)
    rows = np.array([[float(v) for v in line.split(",")] for line in text[1:]])
    assert np.array_equal(rows[:, 5:].astype(bool), blocked)


def test_hyrecro_codec_keeps_the_branch_masks(tmp_path):
    plan = plan_barriers("hyrecro", {"grid": {"min": [0, 0], "max": [4, 2], "counts": [5, 3]}})
    masks = np.zeros((5, 3, 2), dtype=bool)
    masks[:3, :, 0] = masks[2:, :, 1] = True
    r = barriers_from_masks(plan.grid, masks)
    path = tmp_path / "r.npz"
    plan.codec.save(BarrierOutcome(r, 1.0, "complete"), path)
    back = plan.codec.load(path).result
    assert isinstance(back, BranchBarrierResult)
    assert np.array_equal(back.masks, masks) and np.array_equal(back.sigma, r.sigma)
    assert np.array_equal(back.blocked(), r.blocked())
    assert plan.codec.nbytes(BarrierOutcome(r, 1.0, "complete")) >= masks.nbytes
