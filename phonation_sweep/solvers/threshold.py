"""Phonation threshold from the linearised model: equilibrium, eigenvalues, bisection, criticality.

For each reference flow velocity U0 (``Model.flow_factor``) the static equilibrium V_s (the fold pushed by the mean aerodynamic
load, K V_s = Q_aero(V_s, 0)) is found by Newton iteration, continued along U0 from the rest
position.  The same compiled ``model.derivative`` that the nonlinear solver integrates is then
differentiated by central differences about (V_s, 0): the 4x4 Jacobian's eigenvalues decide
stability.  Aerodynamic stiffness, damping and added-mass matrices are reported separately.

U0_crit is the first U0 where the largest real part of the eigenvalues crosses zero: bracketed by
a scan (step ``scan_step``) and refined by bisection to ``tol`` (the fast search locates a fold
of the static branch directly: ``threshold_search.py``).  A complex pair crossing is
``flutter`` (onset frequency f_crit = Im(lambda)/2 pi); a real eigenvalue crossing, or the loss of
the equilibrium branch (a fold of the static solution), is ``divergence``.  No crossing in the
range is the result ``none``.

Criticality: the first Lyapunov coefficient l1 of the Hopf bifurcation (Kuznetsov's formula, the
multilinear forms by finite differences of the same right-hand side): l1 < 0 supercritical,
l1 > 0 subcritical.  Alternatively slow up/down ramps of U0 in the nonlinear solver give onset
and offset velocities (hysteresis).
"""
from __future__ import annotations

import copy
from dataclasses import asdict, dataclass, field

import numpy as np

from ..physics.families import is_family
from ..physics.kernel import kernel
from ..physics.model import D_SIZE, Model
from ..physics.params import ModelParams, ParameterError
from .equilibrium import _scales, static_equilibrium
from .lyapunov import first_lyapunov_coefficient  # noqa: F401  (public here, as before)
from .threshold_search import CENTRAL, _bisect, _find_fast, _growth, _start

#: lattice points the fast search may skip at once (see threshold_search.py)
MAX_STRIDE = 10


@kernel
def _find(U0_lo, U0_hi, step, tol, H0, scales, m, n_grid):
    """The reference search (``search="reference"``): scan and bisect; returns (status, U0_crit, omega, V1, V2) with status 0 none, 1 found,
    2 equilibrium lost (divergence), 3 unstable already at U0_lo, 4 the static equilibrium closes
    the glottis."""
    res = np.zeros(D_SIZE)
    Hbuf = np.empty(n_grid)
    pbuf = np.empty((4, n_grid))
    J2 = np.empty((2, 2))       # unused: the reference's equilibria are Newton's
    # continue the equilibrium from low flow up to U0_lo
    status, s, w, V1, V2 = _start(U0_lo, step, H0, scales, m, res, Hbuf, pbuf, J2, 0, CENTRAL)
    if status >= 0:
        return status, U0_lo, w, V1, V2
    a = U0_lo
    Va1, Va2 = V1, V2
    b = a
    found = False
    why = 0
    while b < U0_hi:
        b = min(a + step, U0_hi)
        s, w, Vb1, Vb2, code = _growth(b, Va1, Va2, H0, scales, m, res, Hbuf, pbuf, J2, 0, CENTRAL)
        if code != 0 or s > 0:
            found = True
            why = code
            break
        a = b
        Va1, Va2 = Vb1, Vb2
    if not found:
        return 0, np.nan, 0.0, Va1, Va2
    # bisection on [a, b]: stable at a; unstable (or no open equilibrium) at b
    return _bisect(a, b, Va1, Va2, why, tol, H0, scales, m, res, Hbuf, pbuf, J2, CENTRAL)


@dataclass(frozen=True)
class Linearisation:
    """The linearised system about the static equilibrium at U0 (SI units).

    ``A`` the 4x4 state matrix, ``eigenvalues`` sorted by decreasing real part [1/s],
    ``modes`` the eigenvectors (columns, state components V1, V2, V1', V2'), and the aerodynamic
    stiffness ``Ka``, damping ``Ba`` and added mass ``Ma`` (generalized force = -Ka V - Ba V' - Ma V'').
    """
    U0: float
    V_eq: np.ndarray
    A: np.ndarray
    eigenvalues: np.ndarray
    modes: np.ndarray
    Ka: np.ndarray
    Ba: np.ndarray
    Ma: np.ndarray
    P_sub: float


def linearise(model: Model, U0: float, about: str = "equilibrium", V_guess=None) -> Linearisation:
    """Linearise about the static equilibrium (``about="equilibrium"``, found from ``V_guess``
    if given) or the undeformed position (``about="rest"``) at U0 [m/s]."""
    if about == "equilibrium":
        V = static_equilibrium(model, U0, V_guess)
        if V is None:
            raise ParameterError(f"U0 = {U0!r} m/s has no static equilibrium (beyond divergence)")
    elif about == "rest":
        V = np.zeros(2)
    else:
        raise ParameterError(f"about = {about!r} is not allowed: must be one of equilibrium, rest")
    sc = _scales(model)
    y0 = np.r_[V, 0.0, 0.0]
    A = np.zeros((4, 4))
    F = np.zeros((2, 4))
    for j in range(4):
        e = np.zeros(4)
        e[j] = 1e-5 * sc[j]
        A[:, j] = (model.rate(y0 + e, U0, phase=1) - model.rate(y0 - e, U0, phase=1)) / (2 * e[j])
        Fp = model.loads(y0 + e, U0, phase=1, frozen=True)["F_aero"]
        Fm = model.loads(y0 - e, U0, phase=1, frozen=True)["F_aero"]
        F[:, j] = (Fp - Fm) / (2 * e[j])
    lam, vec = np.linalg.eig(A)
    order = np.argsort(-lam.real)
    ld = model.loads(y0, U0, phase=1, frozen=True)
    return Linearisation(U0, V, A, lam[order], vec[:, order], -F[:, :2], -F[:, 2:], ld["added_mass"],
                         float(ld["P_sub"]))


@dataclass(frozen=True)
class ThresholdResult:
    """Outcome of the threshold search (SI units; NaN where a number does not apply).

    status: ``ok`` (instability found), ``none`` (stable over the whole range) or ``failed``.
    kind: ``flutter``, ``divergence`` or ``none``; f_crit is NaN for divergence (a real eigenvalue has no frequency).
    """
    U0_crit: float
    f_crit: float
    kind: str
    P_sub_crit: float
    criticality: str
    status: str
    message: str = ""
    lyapunov: float = float("nan")
    U0_onset: float = float("nan")
    U0_offset: float = float("nan")
    U0_range: tuple = (float("nan"), float("nan"))
    V_eq: tuple = (float("nan"), float("nan"))
    extra: dict = field(default_factory=dict)
    P_lung_crit: float = float("nan")
    P_lung_range: tuple = (float("nan"), float("nan"))

    def to_dict(self) -> dict:
        # the fields, ``extra`` copied as asdict copies it (a sweep's point with sensitivities: asdict
        # itself costs a few percent of the point)
        d = {f: getattr(self, f) for f in _RESULT_FIELDS}
        d["extra"] = _copied(self.extra)
        d["U0_range"] = list(self.U0_range)
        d["P_lung_range"] = list(self.P_lung_range)
        d["V_eq"] = list(self.V_eq)
        return d


_RESULT_FIELDS = tuple(ThresholdResult.__dataclass_fields__)


def _copied(value):
    """A copy of ``value`` as ``dataclasses.asdict`` makes one of a field: dicts, lists and tuples
    copied recursively, dataclasses as dicts, numbers and strings as they are, anything else deep-copied."""
    if isinstance(value, dict):
        return {k: _copied(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        items = [_copied(v) for v in value]
        return type(value)(*items) if hasattr(value, "_fields") else type(value)(items)
    if isinstance(value, (float, int, str, bool)) or value is None:
        return value
    if hasattr(type(value), "__dataclass_fields__"):
        return asdict(value)
    return copy.deepcopy(value)


def find_threshold(params: ModelParams | Model, U0_range=(0.01, 10.0), tol: float = 1e-4,
                   criticality: str = "lyapunov", scan_step: float = 0.1, P_lung_range=None, *,
                   sensitivities=None, search: str = "fast", mode: bool = True) -> ThresholdResult:
    """The phonation threshold U0_crit [m/s] of a parameter set; see the module docstring.

    ``criticality``: ``lyapunov`` (first Lyapunov coefficient), ``ramp`` (slow U0 ramps in the
    nonlinear solver, also giving onset/offset velocities) or ``none``.  ``sensitivities``: a list
    of parameter names or ``"all"`` adds ``extra["sensitivities"]`` (``sensitivity.py``; None, the
    default, computes none).  For the airway inlets
    (``airways.py``) the search runs on the enlarged state; the pressure inlet searches the lung
    pressure over ``P_lung_range`` [Pa] (``tol`` and ``scan_step`` then scale by 100 Pa per m/s).
    A model family's parameters (``physics/families``) go to ``family_threshold``: P_sub,crit over
    ``P_lung_range`` (the families have no airways: P_lung = P_sub); their ``sensitivities`` are
    those of P_sub,crit (``family_sensitivity.py``).

    ``search``: ``fast`` (``threshold_search._find_fast``: the same lattice scan and bisection
    with fewer eigen-solves; the same U0_crit wherever max Re lambda crosses zero once in the
    interval found; where the static branch folds, the fold itself, located to rounding, which the
    reference's bisection brackets to about ``tol``) or ``reference`` (every lattice point and
    every bisection step evaluated).
    ``mode=False`` leaves out the critical mode's description in ``extra`` (a sweep's cube does
    not store it).
    """
    if is_family(params):
        from .family_threshold import find_family_threshold
        if sensitivities is not None:    # dP_sub_crit/dtheta (family_sensitivity.py)
            from .family_sensitivity import with_family_sensitivities
            return with_family_sensitivities(params, sensitivities, lambda: find_threshold(
                params, U0_range, tol, criticality, scan_step, P_lung_range))
        return ThresholdResult(**find_family_threshold(params, tol, criticality, scan_step, P_lung_range))
    lo, hi = (float(v) for v in U0_range)
    if not (np.isfinite(lo) and np.isfinite(hi) and 0 < lo < hi <= 100):
        raise ParameterError(f"U0_range = {U0_range!r} m/s is out of range: need 0 < U0_min < U0_max <= 100")
    if not (np.isfinite(tol) and 0 < tol <= 0.1):
        raise ParameterError(f"tol = {tol!r} m/s is out of range: must be > 0 and <= 0.1")
    if not (np.isfinite(scan_step) and 0 < scan_step <= 1.0):
        raise ParameterError(f"scan_step = {scan_step!r} m/s is out of range: must be > 0 and <= 1")
    if criticality not in ("lyapunov", "ramp", "none"):
        raise ParameterError(f"criticality = {criticality!r} is not allowed: must be one of lyapunov, ramp, none")
    if search not in ("fast", "reference"):
        raise ParameterError(f"search = {search!r} is not allowed: must be one of fast, reference")
    model = params if isinstance(params, Model) else Model.from_params(params)
    if sensitivities is not None:
        from .sensitivity import with_sensitivities
        return with_sensitivities(model, sensitivities, lambda: find_threshold(   # a sweep's mode=False holds
            model, U0_range, tol, criticality, scan_step, P_lung_range, search=search, mode=mode))
    if model.inlet != "flow":
        return _find_airways(model, (lo, hi), tol, criticality, scan_step, P_lung_range)
    sc = _scales(model)
    if search == "fast":
        status, U0c, omega, V1, V2 = _find_fast(lo, hi, scan_step, tol, model.flow_factor, sc, model.kernel_args(),
                                                model.geometry.x.shape[0], MAX_STRIDE)
    else:
        status, U0c, omega, V1, V2 = _find(lo, hi, scan_step, tol, model.flow_factor, sc, model.kernel_args(),
                                           model.geometry.x.shape[0])
    rng = (lo, hi)
    if status == 0:
        return ThresholdResult(np.nan, np.nan, "none", np.nan, "none", "none",
                               f"stable for U0 in [{lo:g}, {hi:g}] m/s", U0_range=rng)
    if status == 3:
        return ThresholdResult(np.nan, np.nan, "none", np.nan, "none", "failed",
                               f"already unstable at U0_min = {lo:g} m/s: the threshold lies below it, lower U0_min",
                               U0_range=rng)
    if status in (2, 4) and U0c == lo:
        return ThresholdResult(np.nan, np.nan, "none", np.nan, "none", "failed",
                               f"no open static equilibrium at U0_min = {lo:g} m/s", U0_range=rng)
    y = np.array([V1, V2, 0.0, 0.0])
    P_sub = model.steady_rate(y, U0c)[1]
    if status in (2, 4) or omega < 1e-3 * 2 * np.pi * model.params.structure.f1:
        why = {2: "the static equilibrium branch folds (no equilibrium beyond U0_crit)",
               4: "the static equilibrium closes the glottis (g reaches g_closure)"}.get(
                   status, "a real eigenvalue crosses zero")
        return ThresholdResult(float(U0c), np.nan, "divergence", P_sub, "n/a (divergence)", "ok", why,
                               U0_range=rng, V_eq=(float(V1), float(V2)))
    f_crit = omega / (2 * np.pi)
    crit, l1, onset, offset = "not computed", np.nan, np.nan, np.nan
    message = ""
    if criticality == "lyapunov":
        try:
            l1 = first_lyapunov_coefficient(model, U0c, np.array([V1, V2]))
            crit = "supercritical" if l1 < 0 else "subcritical"
        except (np.linalg.LinAlgError, ValueError) as exc:
            crit, message = "unknown", f"Lyapunov coefficient failed: {exc}"
    elif criticality == "ramp":
        from .hysteresis import ramp_hysteresis
        hy = ramp_hysteresis(model, U0c)
        onset, offset, crit = hy["U0_onset"], hy["U0_offset"], hy["criticality"]
        if hy.get("offset_censored"):     # a bound, never a value
            message = (f"U0_offset censored: below {hy['U0_offset_below']:.6g} m/s (still vibrating at "
                       "the end of the down ramp)")
        if hy.get("reason"):              # no onset (or offset) found: say why
            message = "; ".join(filter(None, (hy["reason"], message)))
    try:
        shape = critical_mode(model, U0c, (V1, V2)) if mode else {}
    except ParameterError as exc:      # the threshold stands; only the mode description is missing
        shape = {"error": str(exc)}
    if criticality == "ramp" and hy.get("offset_censored"):
        shape["U0_offset_below"] = float(hy["U0_offset_below"])
    return ThresholdResult(float(U0c), float(f_crit), "flutter", P_sub, crit, "ok", message, float(l1),
                           float(onset), float(offset), rng, (float(V1), float(V2)), extra=shape)


def _find_airways(model: Model, U0_range, tol, criticality, scan_step, P_lung_range) -> ThresholdResult:
    """find_threshold for the cavity and pressure inlets (see ``airways.py``)."""
    from . import airways

    pressure = model.inlet == "pressure"
    if pressure:
        rng = airways.check_drive_range(model, airways.P_LUNG_RANGE if P_lung_range is None else P_lung_range)
        tol, step, unit, name = 100.0 * tol, 100.0 * scan_step, "Pa", "P_lung"
    else:
        rng = airways.check_drive_range(model, U0_range)
        step, unit, name = scan_step, "m/s", "U0"
    if criticality == "ramp":
        raise ParameterError("criticality = 'ramp' is not allowed with the airway inlets: use lyapunov or none")
    lo, hi = rng
    status, dc, omega, y = airways.find_airway_threshold(model, lo, hi, step, tol)
    # the range searched: P_lung for the pressure inlet (U0 is then a result, not searched)
    kw = {"U0_range": (np.nan, np.nan), "P_lung_range": tuple(rng)} if pressure else {"U0_range": tuple(U0_range)}
    if status == 0:
        return ThresholdResult(np.nan, np.nan, "none", np.nan, "none", "none",
                               f"stable for {name} in [{lo:g}, {hi:g}] {unit} (inlet = {model.inlet})", **kw)
    if status == 3:
        return ThresholdResult(np.nan, np.nan, "none", np.nan, "none", "failed",
                               f"already unstable at {name}_min = {lo:g} {unit}: the threshold lies below it, "
                               f"lower {name}_min", **kw)
    if status in (2, 4) and dc == lo:
        return ThresholdResult(np.nan, np.nan, "none", np.nan, "none", "failed",
                               f"no open static equilibrium at {name}_min = {lo:g} {unit}", **kw)
    U0c = float(y[4] / model.flow_factor) if pressure else float(dc)   # mean U0, Q_in = U0 flow_factor
    P_sub = float(model.loads(y, dc, phase=1, frozen=True)["P_sub"]) if not pressure else \
        float(dc - 2 * model.params.geometry.h * model.params.airways.R_sub * y[4])
    extra = {"P_lung_crit": float(dc)} if pressure else {}
    V_eq = (float(y[0]), float(y[1]))
    if status in (2, 4) or omega < 1e-3 * 2 * np.pi * model.params.structure.f1:
        why = {2: "the static equilibrium branch folds (no equilibrium beyond the threshold)",
               4: "the static equilibrium closes the glottis (g reaches g_min)"}.get(
                   status, "a real eigenvalue crosses zero")
        return ThresholdResult(U0c, np.nan, "divergence", P_sub, "n/a (divergence)", "ok", why, V_eq=V_eq, **kw,
                               **extra)
    crit, l1, message = "not computed", np.nan, ""
    if criticality == "lyapunov":
        try:
            l1 = first_lyapunov_coefficient(model, dc, None, x0=y)
            crit = "supercritical" if l1 < 0 else "subcritical"
        except (np.linalg.LinAlgError, ValueError) as exc:
            crit, message = "unknown", f"Lyapunov coefficient failed: {exc}"
    lam, vec, _ = airways.leading_eigenvalue(model, dc, y)
    q = vec[:2, 0]
    l = model.params.geometry.l
    w1, w2 = q[1] - l * q[0], q[1] + l * q[0]
    mode = {"eigenvalue_real": float(lam[0].real), "eigenvalue_imag": float(abs(lam[0].imag)),
            "amplitude_ratio_w2_w1": float(abs(w2 / w1)),
            "phase_lag_w2_behind_w1_deg": float(np.degrees(np.angle(w1 / w2)) * np.sign(lam[0].imag or 1)),
            "y_eq": [float(v) for v in y]}
    return ThresholdResult(U0c, float(omega / (2 * np.pi)), "flutter", P_sub, crit, "ok", message, float(l1),
                           V_eq=V_eq, extra=mode, **kw, **extra)


def critical_mode(model: Model, U0: float, V_guess=None) -> dict:
    """Shape of the leading mode at U0: amplitude ratio |w2/w1| and the phase by which the
    downstream mass m2 lags the upstream mass m1 [deg] (positive: the lower, upstream part leads,
    the mucosal-wave-like phase difference the seed compares with videostroboscopy)."""
    lin = linearise(model, U0, V_guess=V_guess)
    q = lin.modes[:2, 0]
    l = model.params.geometry.l
    w1, w2 = q[1] - l * q[0], q[1] + l * q[0]
    return {"eigenvalue_real": float(lin.eigenvalues[0].real),
            "eigenvalue_imag": float(abs(lin.eigenvalues[0].imag)),
            "amplitude_ratio_w2_w1": float(abs(w2 / w1)),
            "phase_lag_w2_behind_w1_deg": float(np.degrees(np.angle(w1 / w2)) * np.sign(lin.eigenvalues[0].imag or 1)),
            "Ka": lin.Ka.tolist(), "Ba": lin.Ba.tolist(), "Ma": lin.Ma.tolist()}
