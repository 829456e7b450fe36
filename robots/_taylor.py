"""The ``taylor-stability`` verb shared by the 2-DOF robots (thesis 3.6.1-3.6.4): options
parsing, the analysis of :mod:`kinematics.taylor`, its sign map and brute-force check, and
the JSON. Each robot supplies its :class:`kinematics.taylor.Model` and the parameter values
g0 of its design (:meth:`taylor_model`, :meth:`taylor_defaults`).

Body: ``point`` {output name: value} (the isolated singular point y0, refined to the exact
critical point of S), ``perturb`` [one or two parameter names], optional ``parameters``
{name: value} (g0 overrides, thesis notation), ``span`` [half-width of the sign map per
perturbed parameter, default 0.01], ``samples`` (sign-map samples per axis, 3..101,
default 41), ``check`` (brute-force samples per axis, 0..15, default 0) and
``perturbation`` [one value per perturbed parameter]: the predicted ellipse and the exact
perturbed locus, in the output and input planes, with the cusp count of its image.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from kinematics import FieldError, check_int, check_number
from kinematics import taylor as T

OPTIONS = {"point", "perturb", "parameters", "span", "samples", "check", "perturbation"}
#: magnitude bound of every number given to the verb (relative to the design scale)
MAX_RELATIVE = 1e3
#: status -> the reason, in words
REASONS = {
    "isolated": "y0 is an isolated point of S = 0 (dS/dy = 0, det H11 > 0): the conic (3.62) is an ellipse",
    "crossing": "det H11 < 0: two branches of the locus cross at y0 (not isolated); the conic is a hyperbola",
    "degenerate": "det H11 = 0: S vanishes to second order along a curve through y0; no ellipse (3.6.4)",
    "not-critical": (
        "dS/dy != 0 at y0: y0 is a regular point of a singular curve, so the isolated input singularity "
        "is the image of a curve, not of an isolated output point: the Taylor method does not apply (3.6.4)"
    ),
}
#: names of the closed curves with n cusps (3.5.2, figs. 3.21, 3.25)
SHAPES = {2: "bicuspid", 3: "deltoid", 4: "diamond"}


@dataclass(frozen=True)
class TaylorRequest:
    """A parsed body: g0 ``(d,)``, y0 ``(2,)``, perturbed indices, sign-map spans and sizes."""

    g0: np.ndarray
    y0: np.ndarray
    perturb: tuple[int, ...]
    span: np.ndarray
    samples: int
    check: int
    perturbation: np.ndarray | None


def _numbers(v: Any, field: str, n: int, bound: float, positive: bool = False) -> np.ndarray:
    if not isinstance(v, list) or len(v) != n:
        raise FieldError(field, f"must be a list of {n} number(s)")
    lo = bound * 1e-12 if positive else -bound
    return np.array([check_number(x, f"{field}.{i}", lo, bound) for i, x in enumerate(v)])


def parse(model: T.Model, defaults: Mapping[str, float], body: Mapping[str, Any]) -> TaylorRequest:
    """Check the body (FieldError naming the field) and build the request."""
    unknown = sorted(set(body) - OPTIONS)
    if unknown:
        raise FieldError(unknown[0], f"unknown option; expected one of {sorted(OPTIONS)}")
    scale = max([abs(float(v)) for v in defaults.values()] + [1.0])
    bound = MAX_RELATIVE * scale
    params = dict(defaults)
    given = body.get("parameters", {})
    if not isinstance(given, Mapping):
        raise FieldError("parameters", f"must be an object with some of {list(model.g_names)}")
    for k, v in given.items():
        if k not in model.g_names:
            raise FieldError(f"parameters.{k}", f"unknown; expected one of {list(model.g_names)}")
        params[k] = check_number(v, f"parameters.{k}", -bound, bound)
    point = body.get("point")
    if not isinstance(point, Mapping):
        raise FieldError("point", f"required: an object with {list(model.y_names)}")
    for k in point:
        if k not in model.y_names:
            raise FieldError(f"point.{k}", f"unknown; expected {list(model.y_names)}")
    for k in model.y_names:
        if k not in point:
            raise FieldError(f"point.{k}", "missing")
    y0 = np.array([check_number(point[k], f"point.{k}", -bound, bound) for k in model.y_names])
    perturb = body.get("perturb")
    if not isinstance(perturb, list) or not 1 <= len(perturb) <= 2:
        raise FieldError("perturb", f"must be a list of one or two of {list(model.g_names)}")
    for i, k in enumerate(perturb):
        if not isinstance(k, str) or k not in model.g_names:
            raise FieldError(f"perturb.{i}", f"must be one of {list(model.g_names)}")
    if len(set(perturb)) != len(perturb):
        raise FieldError("perturb", "must name different parameters")
    idx = tuple(model.g_names.index(k) for k in perturb)
    p = len(idx)
    span = _numbers(body.get("span", [0.01] * p), "span", p, bound, positive=True)
    samples = check_int(body.get("samples", 41), "samples", 3, 101)
    check = check_int(body.get("check", 0), "check", 0, 15)
    pert = body.get("perturbation")
    perturbation = None if pert is None else _numbers(pert, "perturbation", p, bound)
    g0 = np.array([float(params[k]) for k in model.g_names])
    return TaylorRequest(g0, y0, idx, span, samples, check, perturbation)


def _finite(value: Any, field: str) -> Any:
    if not np.all(np.isfinite(np.asarray(value, dtype=float))):
        raise FieldError(field, "the Taylor expansion is not finite for these values")
    return value


def _monomials(names: Sequence[str], Q: np.ndarray, L: np.ndarray) -> list[dict[str, Any]]:
    """omega as a list of terms {coefficient, monomial} (the form of (3.72), (3.73))."""
    out: list[dict[str, Any]] = []
    p = len(names)
    for i in range(p):
        for j in range(i, p):
            c = Q[i, i] if i == j else 2 * Q[i, j]
            mono = f"Δ{names[i]}^2" if i == j else f"Δ{names[i]} Δ{names[j]}"
            out.append({"coefficient": float(c), "monomial": mono})
    for i in range(p):
        out.append({"coefficient": float(L[i]), "monomial": f"Δ{names[i]}"})
    return out


def _directions(a: T.Analysis, names: Sequence[str], span: np.ndarray) -> dict[str, Any]:
    """The sign of omega for small perturbations, direction by direction."""
    L, Q = a.omega_linear, a.omega_quadratic
    scale = float(max(np.abs(L).max(), np.abs(Q).max() * float(span.max()), 1e-300))
    if len(names) == 1:
        eps = 1e-3 * float(span[0])
        neg, pos = float(a.omega(np.array([-eps]))), float(a.omega(np.array([eps])))
        return {
            "decrease": "real" if neg < 0 else "imaginary",
            "increase": "real" if pos < 0 else "imaginary",
            "summary": f"Δ{names[0]} < 0: {'real ellipse' if neg < 0 else 'disappears'}; "
            f"Δ{names[0]} > 0: {'real ellipse' if pos < 0 else 'disappears'}",
        }
    t = np.linspace(0, 2 * np.pi, 360, endpoint=False)
    e = np.stack([np.cos(t), np.sin(t)], -1) * 1e-3 * span
    w = a.omega(e)
    frac = float(np.mean(w < 0))
    if np.abs(L).max() > 1e-9 * scale:
        kind = "half-plane"
        summary = (
            f"real ellipse where {L[0]:+.6g} Δ{names[0]} {L[1]:+.6g} Δ{names[1]} < 0 (small perturbations), "
            "disappears on the other side"
        )
    else:
        ev = np.linalg.eigvalsh(Q)
        if ev.max() < 0:
            kind, summary = (
                "always-real",
                "real ellipse for every direction of the perturbation (it never disappears)",
            )
        elif ev.min() > 0:
            kind, summary = "never-real", "disappears for every direction of the perturbation"
        else:
            kind, summary = "cone", "real ellipse inside the cone omega < 0, disappears outside"
    return {"kind": kind, "fraction_real": frac, "summary": summary}


def _probe(a: T.Analysis, span: np.ndarray) -> np.ndarray | None:
    """A small perturbation where omega < 0 (the most negative direction), or None."""
    L, Q = a.omega_linear, a.omega_quadratic
    t = 0.1 * float(span.min())
    if np.abs(L).max() > 0 and np.abs(L).max() * t > np.abs(Q).max() * t * t * 1e-6:
        dp = -t * L / np.linalg.norm(L)
    else:
        w, v = np.linalg.eigh(Q)
        dp = t * v[:, 0]
    return dp if float(a.omega(dp)) < 0 else None


def _curve_json(model: T.Model, g: np.ndarray, pts: np.ndarray) -> dict[str, Any]:
    x = model.inverse(pts, np.broadcast_to(g, (len(pts), len(g)))) if len(pts) else np.zeros((0, 2))
    return {"output": np.round(pts, 14).tolist(), "input": np.round(x, 14).tolist()}


def run(model: T.Model, defaults: Mapping[str, float], body: Mapping[str, Any]) -> dict[str, Any]:
    """The verb: parse, analyse, sign map, optional brute force and perturbation."""
    req = parse(model, defaults, body)
    names = [model.g_names[i] for i in req.perturb]
    with np.errstate(all="ignore"):
        try:
            a = T.analyse(model, req.y0, req.g0, req.perturb)
        except np.linalg.LinAlgError:
            raise FieldError("point", "the expansion is singular at this point") from None
    _finite([a.S0, *a.grad_y, *a.H11_half.ravel(), *a.K.ravel(), *a.omega_quadratic.ravel()], "point")
    x0 = model.inverse(a.y0, req.g0)
    out: dict[str, Any] = {
        "parameters": dict(zip(model.g_names, req.g0.tolist(), strict=True)),
        "perturb": names,
        "point": dict(zip(model.y_names, a.y0.tolist(), strict=True)),
        "input_point": dict(zip(model.x_names, np.asarray(x0, float).tolist(), strict=True)),
        "status": a.status,
        "applies": a.status == "isolated",
        "reason": REASONS[a.status],
        "S0": a.S0,
        "grad_y": a.grad_y.tolist(),
        "H11_half": a.H11_half.tolist(),
        "K": {n: a.K[:, i].tolist() for i, n in enumerate(names)},
        "u": {
            "linear": dict(zip(names, a.u_linear.tolist(), strict=True)),
            "quadratic": a.u_quadratic.tolist(),
        },
        "omega": {
            "linear": a.omega_linear.tolist(),
            "quadratic": a.omega_quadratic.tolist(),
            "terms": _monomials(names, a.omega_quadratic, a.omega_linear),
        },
    }
    if a.status != "isolated":
        return out
    out["directions"] = _directions(a, names, req.span)
    axes = [np.linspace(-s, s, req.samples) for s in req.span]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1)
    out["sign_map"] = {"axes": [ax.tolist() for ax in axes], "omega": a.omega(grid).tolist()}
    with np.errstate(all="ignore"):
        probe = _probe(a, req.span)
        if probe is not None:
            loop = T.exact_loop(model, a, req.g0, probe)
            n = T.cusp_count(model, T.perturbed(req.g0, req.perturb, probe), loop) if len(loop) else 0
            out["shape"] = {
                "perturbation": probe.tolist(),
                "cusps": n,
                "name": SHAPES.get(n, f"{n}-cusp curve"),
            }
        if req.check:
            out["check"] = _check(model, a, req)
        if req.perturbation is not None:
            out["perturbation"] = _perturbation(model, a, req, req.perturbation)
    return out


def _check(model: T.Model, a: T.Analysis, req: TaylorRequest) -> dict[str, Any]:
    """Brute force: the exact locus recomputed on a ``check x check`` grid of perturbations."""
    axes = [np.linspace(-s, s, req.check) for s in req.span]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, len(req.perturb))
    rows, agree, total = [], 0, 0
    for dp in pts:
        if not np.any(dp):
            continue
        w = float(a.omega(dp))
        exact = T.exact_has_loop(model, a, req.g0, dp)
        if exact is not None:
            total += 1
            agree += int(exact == (w < 0))
        rows.append({"perturbation": dp.tolist(), "omega": w, "exact_loop": exact})
    return {"agree": agree, "total": total, "points": rows}


def _perturbation(model: T.Model, a: T.Analysis, req: TaylorRequest, dp: np.ndarray) -> dict[str, Any]:
    g = T.perturbed(req.g0, req.perturb, dp)
    pred = T.ellipse_points(a, dp)
    loop = T.exact_loop(model, a, req.g0, dp)
    return {
        "omega": float(a.omega(dp)),
        "predicted": _curve_json(model, g, pred),
        "exact": _curve_json(model, g, loop),
        "exact_loop": T.exact_has_loop(model, a, req.g0, dp),
        "cusps": T.cusp_count(model, g, loop) if len(loop) else 0,
    }
