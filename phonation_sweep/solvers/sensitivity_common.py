"""What the local sensitivities share (``sensitivity.py`` at Hopf points and closure,
``sensitivity_fold.py`` at folds): the parameters, the critical point of a ThresholdResult, its
outputs (U0, P_sub), the parameter steps, the difference stencils, the critical eigenvalue and its
first-order derivative, and the entries of the result (the model families' ``family_sensitivity.py``
shares the stencils and the eigenvalue derivative)."""
from __future__ import annotations

import numpy as np
import scipy.linalg

from ..physics.model import Model
from ..physics.model_batch import stack, steady_rates
from ..physics.perturbed import perturbed_model
from ..physics.params import PARAM_UNITS, ModelParams, ParameterError, inapplicable

#: the continuous parameters a threshold can depend on, in the order reported
CONTINUOUS = ("L", "l_over_L", "L1_over_L", "L0_over_L", "L2_over_L", "gap", "h", "shape_scale",
              "rho_tissue", "f1", "f2", "df1", "df2", "rho", "nu", "eta", "poiseuille_coefficient",
              "kH", "E", "poisson", "R_supra", "L_supra", "g_closure",
              "V_sub", "c_air", "R_sub", "L_sub", "g_min", "mean_free_path")
#: typical sizes for the step of a parameter whose value is 0 (SI units)
ZERO_SCALE = {"R_supra": 1e6, "R_sub": 1e6, "L_supra": 1e3, "L_sub": 1e3, "df1": 10.0, "df2": 10.0,
              "mean_free_path": 1e-7, "g_min": 1e-9, "g_closure": 1e-5, "kH": 100.0, "nu": 1e-5,
              "poiseuille_coefficient": 1.0, "L0_over_L": 0.1, "L2_over_L": 0.1}
DIFFERENCES = ("forward", "central")


def applicable_names(params: ModelParams) -> list[str]:
    """The continuous parameters that act with the inlet of ``params`` (E and poisson only when
    kH_from_material; P_lung never: it is the pressure inlet's drive)."""
    names = [n for n in CONTINUOUS if not inapplicable(params, [n])]
    if not params.contact.kH_from_material:
        names = [n for n in names if n not in ("E", "poisson")]
    return names


def resolve_names(params: ModelParams, names) -> list[str]:
    """``"all"`` -> ``applicable_names``; a list is checked (one clear line for a name that is not
    a continuous parameter) and the names that do not act with the inlet are dropped."""
    if isinstance(names, str):
        if names != "all":
            names = [n.strip() for n in names.split(",") if n.strip()]
        else:
            return applicable_names(params)
    check_not_empty(names)
    out = []
    for n in names:
        if n not in CONTINUOUS:
            raise ParameterError(f"sensitivity parameter {n!r} is not allowed: must be one of "
                                 f"{', '.join(CONTINUOUS)} or 'all'")
        if n in applicable_names(params) and n not in out:
            out.append(n)
    return out


def check_not_empty(names) -> None:
    """ParameterError for an explicit, empty list of names (``sensitivities=[]``, ``--sensitivities=``):
    it would give no sensitivities at all, silently."""
    if not list(names):
        raise ParameterError("sensitivities: the list of parameter names is empty: give NAME,... "
                             "or 'all' (or leave the option out)")


def critical_point(model: Model, result) -> tuple[float, np.ndarray]:
    """(drive, equilibrium state) of a ThresholdResult: U0_crit or P_lung_crit, and the state."""
    drive = result.P_lung_crit if model.inlet == "pressure" else result.U0_crit
    if model.inlet == "flow":
        y0 = np.r_[np.asarray(result.V_eq, dtype=float), 0.0, 0.0]
    else:
        y0 = np.asarray(result.extra.get("y_eq", np.r_[result.V_eq, np.zeros(model.n_state - 2)]), dtype=float)
    return float(drive), y0


def observables(model: Model, y, drive: float) -> np.ndarray:
    """(U0 [m/s], P_sub [Pa]) at an equilibrium state, as ``find_threshold`` reports them."""
    return rate_and_observables(model, y, drive)[1]


def rate_and_observables(model: Model, y, drive: float) -> tuple[np.ndarray, np.ndarray]:
    """(the open-glottis rate dy/dt, ``observables``) at the state y and the drive, from one kernel
    call."""
    dy, P_sub = model.steady_rate(y, drive)
    return dy, observed(model, y, drive, P_sub)


def observed(model: Model, y, drive: float, P_sub: float) -> np.ndarray:
    """``observables`` from the P_sub [Pa] of ``Model.steady_rate`` at the state y and the drive."""
    if model.inlet == "pressure":
        U0 = y[4] / model.flow_factor
        P_sub = drive - 2 * model.params.geometry.h * model.params.airways.R_sub * y[4]
    else:
        U0 = drive
    return np.array([U0, P_sub], dtype=float)


def observables_gradient(model: Model, y, drive: float, scales) -> np.ndarray:
    """d observables / d state (2, n_state) at y by central differences, steps 1e-3 of ``scales``
    (the 2 n_state states in one compiled call, ``physics.model_batch``)."""
    n = y.shape[0]
    E = np.zeros((n, n))
    for j in range(n):
        E[j, j] = 1e-3 * scales[j]
    Y = np.concatenate([y + E, y - E])
    P_sub = steady_rates(stack([model]), np.zeros(2 * n, dtype=np.int64), Y, np.full(2 * n, drive))[1]
    G = np.empty((2, n))
    for j in range(n):
        G[:, j] = (observed(model, Y[j], drive, P_sub[j]) - observed(model, Y[n + j], drive, P_sub[n + j])) / (2 * E[j, j])
    return G


def step_size(params: ModelParams, name: str, rel_step: float) -> float:
    """h = rel_step |theta|, or rel_step times ZERO_SCALE for a parameter whose value is 0."""
    v = float(params.get(name))
    return rel_step * (abs(v) if v != 0 else ZERO_SCALE.get(name, 1.0))


def perturbed_steps(model: Model, name: str, rel_step: float, difference: str) -> tuple[list, float]:
    """(perturbed models, h): at [theta + h] (forward) or [theta + h, theta - h] (central), by
    ``physics.perturbed.perturbed_model``; a step that leaves the allowed range is taken the other
    way (forward) or made one-sided."""
    v = float(model.params.get(name))
    h = step_size(model.params, name, rel_step)

    def at(x):
        try:
            return perturbed_model(model, name, x)
        except ParameterError:
            return None
    up = at(v + h)
    down = at(v - h) if difference == "central" or up is None else None
    if up is not None and down is not None:
        return [up, down], h
    if up is not None:
        return [up], h
    if down is not None:
        return [down], -h
    raise ParameterError(f"{name} = {v!r}: no step of {h:g} stays in its allowed range")


def entry(model: Model, name: str, dd: float, dobs, df: float, U0_crit: float, note: str = "") -> dict:
    """One parameter's entry of the sensitivities (see ``threshold_sensitivities``); ``note`` says
    why the numbers are missing (NaN) where they could not be computed."""
    theta = float(model.params.get(name))
    e = {"dU0_crit": float(dobs[0]), "df_crit": float(df), "dP_sub_crit": float(dobs[1])}
    if model.inlet == "pressure":
        e["dP_lung_crit"] = float(dd)
    e["elasticity_U0_crit"] = float(theta / U0_crit * dobs[0])
    e["unit"] = PARAM_UNITS.get(name, "1")
    if note:
        e["note"] = note
    return e


#: difference weights: offset k (in steps h, 0 the critical point itself) -> weight
STENCILS = {"central": {1: 0.5, -1: -0.5}, "forward": {0: -1.0, 1: 1.0}, "backward": {0: 1.0, -1: -1.0},
            "plus": {0: -1.5, 1: 2.0, 2: -0.5}, "minus": {0: 1.5, -1: -2.0, -2: 0.5}}
#: the stencils tried in turn: where a side has no equilibrium (a Hopf point beside a fold, the
#: closure just ahead) or leaves the parameter's range, the one-sided stencil of the other side
#: (second order for central differences)
FALLBACK = {"central": ("central", "plus", "minus"), "forward": ("forward", "backward")}


def stencil(evaluate, base, difference: str):
    """({k: evaluate(k)}, weights) of the first stencil of FALLBACK whose points all evaluate
    (ParameterError: no equilibrium or parameter out of range); ParameterError if none does."""
    cache = {0: base}
    for name in FALLBACK[difference]:
        w = STENCILS[name]
        try:
            for k in w:
                if k not in cache:
                    cache[k] = evaluate(k)
        except ParameterError:
            continue
        return {k: cache[k] for k in w}, w
    raise ParameterError("no difference stencil has a static equilibrium on all its points")


def apply_stencil(stencil, fn, h):
    """The derivative of ``fn(evaluation)`` from a stencil of ``stencil`` with step h."""
    vals, w = stencil
    return sum(w[k] * fn(vals[k]) for k in w) / h


def critical_eigen(A):
    """(lambda, right v, left w) of the eigenvalue of largest real part (of a complex pair, the one
    with Im > 0); w^H A = lambda w^H."""
    lam, vl, vr = scipy.linalg.eig(A, left=True, right=True)
    top = np.max(lam.real)
    near = np.flatnonzero(np.abs(lam.real - top) <= 1e-9 * max(1.0, np.max(np.abs(lam))))
    k = near[np.argmax(lam[near].imag)]
    return lam[k], vr[:, k], vl[:, k]


def eig_derivative(dA, v, w) -> complex:
    """lambda' = w^H dA v / (w^H v): first-order perturbation of a simple eigenvalue."""
    return complex(np.conj(w) @ dA @ v / (np.conj(w) @ v))


def directions(v, scales, rel: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
    """The state offsets (4, n) and the factors 1/(2 e) (2,) with which ``matrix_vector`` differences
    along Re v and Im v: the largest component's step ``rel`` of ``scales`` (the state scales).
    The step is 100x that of ``airways.jacobian``'s columns: along one direction the truncation
    error (~rel^2) stays far below the kernel's non-smoothness at small steps, which at 1e-5 left
    ~1e-4 of the derivative as noise (docs/sensitivity.md).  A real v has no step along Im v."""
    P = np.array([np.real(v), np.imag(v)])
    size = np.max(np.abs(P) / scales, axis=1)
    e = np.where(size > 0, rel / np.where(size > 0, size, 1.0), 1.0)
    D = e[:, None] * P
    return np.concatenate([D, -D]), 1.0 / (2 * e)


def matrix_vector(model: Model, y, drive: float, dirs) -> np.ndarray:
    """A(y) v [rate units], A the Jacobian of the open-glottis right-hand side at the state y and the
    drive, for the complex vector v of ``dirs = directions(v, ...)``: central differences along
    Re v and Im v, the four states in one compiled ``Model.rates`` call (a third of
    ``airways.jacobian``'s cost for the product an eigenvalue derivative needs)."""
    return product(model.rates(y + dirs[0], drive, phase=1), dirs)[0]


def product(F, dirs) -> np.ndarray:
    """The products A v (k, n) from the open-glottis rates F (4 k, n): k blocks of four rows at the
    states y + dirs[0] (``matrix_vector``'s differences, for k states y at once)."""
    F = F.reshape(-1, 4, F.shape[-1])
    d = (F[:, :2] - F[:, 2:]) * dirs[1][:, None]
    return d[:, 0] + 1j * d[:, 1]
