"""Local sensitivities of a threshold to every continuous parameter, by implicit differentiation.

At a Hopf point (flutter) the threshold is the drive d (U0 [m/s], or P_lung [Pa] for the pressure
inlet) where the leading eigenvalue lambda(d, theta) of the state matrix A(d, theta) has
Re lambda = 0.  Differentiating that condition (implicit function theorem),

    dd_crit/dtheta = - Re lambda_theta / Re lambda_d,   lambda_x = w^H (dA/dx) v / (w^H v),

with v, w the right and left eigenvectors of the critical eigenvalue (first-order perturbation of
a simple eigenvalue).  dA/dx is the total derivative of the matrix at the critical state, the
static equilibrium moving with x: to first order y_x = -A^-1 f_x (f_x the partial derivative of the
right-hand side at the fixed critical state), so (dA/dx) v is differenced along y + k h y_x
(``matrix_vector``: the same compiled right-hand side, differenced along Re v and Im v), with the
perturbed models of ``physics.perturbed``; no equilibrium is solved again and the threshold search
is never repeated.  Dropping y's second-order term changes a central difference by O(h^2), its own
order.  f_crit = Im lambda / 2 pi and every output of the critical state (U0, P_sub)
then follow by the chain rule, e.g. dP_sub/dtheta = P_theta + P_d dd_crit/dtheta, each partial
derivative along the same linearised equilibrium.

At a divergence where the static branch folds (no equilibrium beyond it), det A = 0 on the branch
f(y, d, theta) = 0; the fold is located by Newton on the extended system (f = 0, det A = 0), and

    dd_crit/dtheta = - u^T f_theta / u^T f_d,   u the left null vector of A = f_y,

(the partial derivatives at fixed state); the state moves along y' = y_p + alpha v (A y_p =
-(f_theta + f_d d'), alpha from d(det A) = 0), which gives dP_sub and dU0 (pressure inlet).  Where
the equilibrium closes the glottis (g reaches the closure gap), g(y(d, theta), theta) = g_c is
differentiated with the equilibrium solved again at theta +- h.  The elasticity is
(theta / U0_crit) dU0_crit/dtheta [-].

Steps: ``difference="central"`` (two perturbed models per parameter, error O(h^2), the default,
h = 1e-3 |theta|) or ``"forward"`` (one, O(h), h = 1e-4 |theta|); at a closure 0.3 times these.  h
is ``rel_step`` |theta|, or ``rel_step`` times a typical size (ZERO_SCALE) for a parameter whose
value is 0 (e.g. R_supra).  Where a side leaves the parameter's range (or, at a closure, has no
equilibrium), the one-sided stencil of the other side (FALLBACK).  The kernel is smooth only down to
a floor: the Jacobian's columns (steps 1e-5 of the state scales) to ~1e-4 of its derivative, so
``matrix_vector`` differences with 1e-3 of them, and smaller parameter steps do not help
(docs/sensitivity.md).  Parameters that do not act with the inlet (``physics.params.INLET_ONLY``)
are absent from the result, never zero.
"""
from __future__ import annotations

import numpy as np

from ..physics.model import Model
from ..physics.model_batch import stack, steady_rates
from ..physics.perturbed import complete_static_psub, perturbed_model
from ..physics.params import ParameterError
from . import airways
from .sensitivity_common import (CONTINUOUS, DIFFERENCES, FALLBACK, STENCILS, applicable_names,  # noqa: F401
                                 apply_stencil as _apply, critical_eigen, critical_point, eig_derivative as _eig_derivative,
                                 directions, entry as _entry, matrix_vector, observables, observables_gradient, observed,
                                 product, rate_and_observables, resolve_names, stencil as _stencil,
                                 step_size)


def _state(model: Model, drive: float, guess):
    """The static equilibrium at the drive from ``guess``; ParameterError if there is none."""
    y = airways.equilibrium_state(model, drive, guess)
    if y is None:
        raise ParameterError(f"no static equilibrium at drive = {drive:g} near the critical state")
    return y


def _state_and_matrix(model: Model, drive: float, guess):
    y = _state(model, drive, guess)
    return y, airways.jacobian(model, y, drive)


def matrix_derivative(model: Model, name: str, drive: float, y, h: float, central: bool = True):
    """Total dA/dtheta [A's units per unit of theta] at the equilibrium y of the drive: the
    equilibrium solved again at theta +- h, the matrix by ``airways.jacobian`` there
    (central difference if ``central``, else forward).  ``name="drive"`` differentiates in the
    drive.  Used by the Taylor-convergence test."""
    def at(x):
        if name == "drive":
            return _state_and_matrix(model, x, y)[1]
        m = Model.from_params(model.params.with_overrides({name: x}))
        return _state_and_matrix(m, drive, y)[1]
    x0 = drive if name == "drive" else float(model.params.get(name))
    if central:
        return (at(x0 + h) - at(x0 - h)) / (2 * h)
    return (at(x0 + h) - at(x0)) / h


def threshold_sensitivities(model: Model, result, names="all", difference: str = "central",
                            rel_step: float | None = None) -> dict:
    """``{name: {"dU0_crit", "df_crit", "dP_sub_crit", ("dP_lung_crit"), "elasticity_U0_crit",
    "unit"}}`` at the threshold ``result`` of ``model`` (see the module docstring); derivatives
    in SI units per unit of the parameter, whose SI unit ``unit`` names.  Empty if the result has
    no threshold (status not ok or kind none)."""
    if difference not in DIFFERENCES:
        raise ParameterError(f"difference = {difference!r} is not allowed: must be one of {', '.join(DIFFERENCES)}")
    if result.status != "ok" or result.kind not in ("flutter", "divergence"):
        return {}
    names = resolve_names(model.params, names)
    closure = result.kind == "divergence" and "closes" in result.message
    if rel_step is None:   # closure differences g, a smooth state quantity, not a differenced matrix
        rel_step = (1e-4 if difference == "forward" else 1e-3) * (0.3 if closure else 1.0)
    drive, y0 = critical_point(model, result)
    if result.kind == "divergence" and "closes" not in result.message:
        if "folds" in result.message:
            from .sensitivity_fold import fold_sensitivities
            return fold_sensitivities(model, drive, y0, names, difference, rel_step)
    if not closure:
        return _hopf_sensitivities(model, result, names, difference, rel_step, drive, y0)
    return _closure_sensitivities(model, result, names, difference, rel_step, drive, y0)


def _closure_sensitivities(model: Model, result, names, difference: str, rel_step: float, drive: float, y0) -> dict:
    """The entries where the equilibrium closes the glottis: g(y(d, theta), theta) = g_c, the
    equilibrium solved again at each point of the stencils (no matrix is needed)."""
    y = _state(model, drive, y0)
    base = (model, drive, y)
    hd = rel_step * drive
    sd = _stencil(lambda k: (model, drive + k * hd, _state(model, drive + k * hd, y)), base, difference)
    obs_d = _apply(sd, _obs, hd)
    crit_d = _apply(sd, _gap_margin, hd)
    out = {}
    for name in names:
        h = step_size(model.params, name, rel_step)
        theta = float(model.params.get(name))

        def at(k):
            m = perturbed_model(model, name, theta + k * h)
            return (m, drive, _state(m, drive, y))
        try:
            st = _stencil(at, base, difference)
        except ParameterError as exc:   # the branch ends within h
            out[name] = _entry(model, name, np.nan, (np.nan, np.nan), np.nan, result.U0_crit, note=str(exc))
            continue
        dd = -_apply(st, _gap_margin, h) / crit_d
        out[name] = _entry(model, name, dd, _apply(st, _obs, h) + obs_d * dd, np.nan, result.U0_crit)
    return out


def _hopf_sensitivities(model: Model, result, names, difference: str, rel_step: float, drive: float, y0) -> dict:
    """The entries at a Hopf point (or a real eigenvalue crossing zero): lambda_x = w^H (dA/dx) v /
    (w^H v) for x = the drive and each parameter, (dA/dx) v differenced (``matrix_vector``) along the
    equilibrium linearised in x, y(x + k h) = y + k h y_x with y_x = -A^-1 df/dx (df/dx at the
    fixed critical state): no equilibrium is solved again, and the linearisation's error is O(h^2)
    in the differences, the order of the central stencil (docs/sensitivity.md).  The outputs
    likewise: d obs/dx = (partial at the fixed state) + (d obs/dy) y_x.  Every stencil's models are
    built first; their steady pressures at rest (where the step moves the flow), their rates at y,
    then their products A v at y + k h y_x are three compiled calls for all of them
    (``physics.model_batch``: the numbers of one call per model and state)."""
    y, A = _state_and_matrix(model, drive, y0)
    lam, v, w = critical_eigen(A)
    S = airways.state_scales(model, drive)
    wv = np.conj(w) @ v
    A_inv = np.linalg.inv(A)
    dirs = directions(v, S)
    G = observables_gradient(model, y, drive, S)
    base = (model, drive)
    hd = rel_step * drive
    plans = [("drive", hd, _stencil(lambda k: (model, drive + k * hd), base, difference))]
    out = {}
    pending = []        # models whose steady pressure at rest is computed for all at once
    for name in names:
        h = step_size(model.params, name, rel_step)
        theta = float(model.params.get(name))
        try:
            plans.append((name, h, _stencil(lambda k: (perturbed_model(model, name, theta + k * h, pending), drive),
                                            base, difference)))
        except (ParameterError, np.linalg.LinAlgError) as exc:
            out[name] = _entry(model, name, np.nan, (np.nan, np.nan), np.nan, result.U0_crit, note=str(exc))
    models = {id(model): model}     # every model of every stencil, once, the critical one first
    points = [base] + [p for _, _, (vals, _) in plans for k, p in vals.items() if k != 0]
    for m in [m for m, _ in points] + pending:
        models.setdefault(id(m), m)
    order = {key: i for i, key in enumerate(models)}
    stacked = stack(list(models.values()))
    complete_static_psub(pending, stacked, [order[id(m)] for m in pending])
    rates, psub = steady_rates(stacked, [order[id(m)] for m, _ in points], np.tile(y, (len(points), 1)),
                               [d for _, d in points])
    evals = iter([(m, d, rates[i], observed(m, y, d, psub[i])) for i, (m, d) in enumerate(points)])
    base_eval = next(evals)
    # the products A v: at the critical point (k = 0, shared), then at y + k h y_x for each stencil point
    rows, index, drives, stencils = [y + dirs[0]], [0] * 4, [drive] * 4, []
    for _, h, (vals, wts) in plans:
        st = ({k: base_eval if k == 0 else next(evals) for k in vals}, wts)
        y_x = -A_inv @ _apply(st, lambda r: r[2], h)      # the equilibrium's dy/dx
        stencils.append((st, y_x, len(rows)))
        for k, r in st[0].items():
            if k != 0:
                rows.append(y + k * h * y_x + dirs[0])
                index += [order[id(r[0])]] * 4
                drives += [r[1]] * 4
    products = product(steady_rates(stacked, index, np.concatenate(rows), drives)[0], dirs)
    lam_d = obs_d = None
    for (name, h, _), (st, y_x, row) in zip(plans, stencils):
        Av = {}
        for k in st[0]:
            Av[k] = products[0] if k == 0 else products[row]
            row += k != 0
        lam_x = complex(np.conj(w) @ _apply((Av, st[1]), lambda a: a, h) / wv)
        obs_x = _apply(st, lambda r: r[3], h) + G @ y_x
        if name == "drive":
            lam_d, obs_d = lam_x, obs_x
            continue
        dd = -lam_x.real / lam_d.real
        out[name] = _entry(model, name, dd, obs_x + obs_d * dd,     # a divergence has no frequency
                           (lam_x.imag + lam_d.imag * dd) / (2 * np.pi) if result.kind == "flutter" else np.nan,
                           result.U0_crit)
    return {name: out[name] for name in names}


def _obs(r):
    return observables(r[0], r[2], r[1])


def _gap_margin(r):
    """g - g_c at an evaluation (model, drive, y): the closure condition is g = g_c."""
    m = r[0]
    gc = m.params.numerics.g_closure if m.inlet == "flow" else m.params.airways.g_min
    return m.loads(r[2], r[1], phase=1, frozen=True)["g"] - gc


def with_sensitivities(model: Model, names, search):
    """The ThresholdResult of ``search()`` with ``extra["sensitivities"]`` (empty where there is no
    threshold); the names are checked first, so a bad name fails before any work."""
    resolve_names(model.params, names)
    from dataclasses import replace
    result = search()
    try:
        sens = threshold_sensitivities(model, result, names)
    except (ParameterError, np.linalg.LinAlgError) as exc:   # the threshold stands; say why there are none
        return replace(result, extra={**result.extra, "sensitivities": {}},
                       message="; ".join(filter(None, (result.message, f"sensitivities failed: {exc}"))))
    return replace(result, extra={**result.extra, "sensitivities": sens})
