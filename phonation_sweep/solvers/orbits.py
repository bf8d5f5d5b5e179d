"""Periodic orbits of the impacting fold by shooting on the event-driven solver, and their Floquet
multipliers.

Poincare section: the lift velocity V2' crossing zero upward, i.e. the instant of widest opening
(V2 positive closes).  There the glottis is open and far from the closure, impact and release
events, so the section is crossed transversally and the flow map is smooth around it; an orbit
that never opens is not a vibration.

Unknowns: the state on the section (every component but V2', which is zero there) and the period
T; for continuation also the parameter (``U0``).  The equations are phi_T(y0) - y0 = 0, with the
flow map phi integrated by the same RK4 + event location (``simulate.integrate``) as a run, so
impacts and the closure/opening of the glottis are handled by the solver's own event location
(with a much tighter event tolerance, so that the map is smooth enough for finite differences).
The Jacobian (the monodromy matrix M = d phi_T / d y0, the flow f = d phi/dT at T and d phi/dU0)
comes from forward finite differences, one integration of a period per column.

Floquet multipliers: the eigenvalues of M; one of them is the trivial multiplier 1 along the
flow.  The other n - 1 are the eigenvalues of the Poincare map's Jacobian
DP = (I - f e^T / (e . f)) M restricted to the section (e the section normal), and decide
stability: the orbit is stable if all lie inside the unit circle.

The state vector is treated as opaque: its size is read from the model's initial state; only the
index of V2' (the section) is named.  The continuation parameter is a name: the drive of the
inlet (``U0``, the inlet velocity, for the flow and cavity inlets; ``P_lung``, the lung pressure,
for the pressure inlet) or any numeric model parameter (the model is rebuilt for each value).

Airway inlets (``airways.py``): the state has ``Model.n_state`` = 5 (pressure: + Q_in) or 6
(cavity: + Q_in, P_sub) components; the glottis counts as closed below ``airways.g_min`` (the
closure gap of the flow map), and the integrator's sub-steps of the relaxation time of Q_in
(``airways.tau_fraction``, ``airways.gap_fraction``) are used as in a run.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..physics.geometry import throat
from ..physics.model import Model
from ..physics.params import ParameterError
from ..physics.perturbed import perturbed_model
from .simulate import EV_IMPACT, integrate

#: index of the lift velocity V2' in the state vector (the Poincare section is V2' = 0, upward)
I_SECTION = 3
#: event tolerance of the flow map [s] (bisection; far below the run's, so the map is smooth)
EVENT_TOL = 1e-13
#: relative finite-difference step of the Jacobian columns (fraction of a component's scale)
FD_STEP = 1e-5


class OrbitError(ValueError):
    """Shooting or continuation could not proceed (printed as one line, exit code 2)."""
    user_facing = True


# -- the problem: a model, a parameter name and the flow map --------------------------------
@dataclass
class OrbitProblem:
    """The flow map of ``model`` with the parameter ``param`` (``U0`` or a model parameter) free.

    ``U0`` is the inlet velocity used when ``param`` is another parameter [m/s].
    """
    model: Model
    param: str = "U0"
    U0: float = float("nan")
    _cache: dict = field(default_factory=dict, repr=False)

    def __post_init__(self):
        from .airways import drive_name

        drive = drive_name(self.model)
        if self.param in ("U0", "P_lung") and self.param != drive:
            raise ParameterError(f"param = {self.param!r} is not allowed with inlet = {self.model.inlet!r}: "
                                 f"its drive is {drive}")
        if self.param != drive:
            names = self.model.params.names()
            if self.param not in names:
                raise ParameterError(f"param = {self.param!r} is not allowed: must be U0 or one of "
                                     f"{', '.join(sorted(names))}")
            if not np.isfinite(self.U0):
                raise ParameterError(f"U0 = {self.U0!r} m/s is not allowed: continuing in {self.param} "
                                     "needs a fixed finite U0")

    @property
    def is_drive(self) -> bool:
        """True if the parameter is the inlet's drive (U0 or P_lung), False for a model parameter."""
        return self.param in ("U0", "P_lung")

    @property
    def gc(self) -> float:
        """Closure gap of the flow map [m]: ``g_closure`` (flow inlet) or ``g_min`` (airway inlets)."""
        p = self.model.params
        return p.numerics.g_closure if self.model.inlet == "flow" else p.airways.g_min

    @property
    def n(self) -> int:
        """Size of the state vector."""
        return len(self.rest_state())

    def rest_state(self) -> np.ndarray:
        """The state vector at rest (its length is the model's state size: ``model.n_state`` if
        the model declares one, else displacements and rates of the structure)."""
        n = getattr(self.model, "n_state", 2 * self.model.structure.M.shape[0])
        return np.zeros(int(n))

    def at(self, value: float) -> tuple[Model, float]:
        """(model, U0) at a parameter value."""
        if self.is_drive:
            return self.model, float(value)
        key = float(value)
        if key not in self._cache:
            self._cache.clear()
            # from_params(with_overrides) bit for bit, reusing the parts the step does not change
            self._cache[key] = perturbed_model(self.model, self.param, key)
        return self._cache[key], self.U0

    def scales(self) -> np.ndarray:
        """Typical size of each state component (finite differences, norms)."""
        from .equilibrium import _scales

        s = _scales(self.model)
        n = self.n
        if n > s.size:   # airway states: Q_in (the flow at 1 m/s or its factor) and P_sub (100 Pa)
            from .airways import state_scales
            s = np.r_[s, state_scales(self.model, 1.0)[s.size:n]]
        return s[:n]

    def flow(self, y0, T: float, value: float, samples: bool = False):
        """Integrate from state ``y0`` at t = 0 over ``T`` seconds at parameter ``value``.

        Returns (y(T), status, n_impacts) or, with ``samples``, (ts, ys, phases, diag, status,
        n_impacts), ``diag`` the per-sample ``simulate.diagnostics`` columns the integrator took from
        its own rate evaluations.  status 0 ok, 2 blew up.
        """
        model, U0 = self.at(value)
        p = model.params
        geo = model.geometry
        num = p.numerics
        y0 = np.asarray(y0, dtype=float)
        gc = self.gc
        phase = 1 if throat(y0[0], y0[1], geo.coef)[0] > gc else 0
        n_steps = int(np.ceil(T / num.dt))
        every = 1 if samples else n_steps + 1
        ps2, ps1 = model.static_psub_coef
        (ts, ys, ws, ph, n_out, ev_t, ev_k, n_ev, y, w, phase, status, n_step, dg) = integrate(
            y0.copy(), np.zeros(2), phase, 0.0, float(T), num.dt, 0, U0, 0.0, model.flow_factor, ps2, ps1,
            gc, EVENT_TOL, every, 2.0, 20 * geo.H0, model.kernel_args(), geo.x.shape[0],
            num.near_closure_substeps, p.airways.tau_fraction, p.airways.gap_fraction)
        n_imp = int(np.sum(ev_k[:n_ev] == EV_IMPACT))
        if samples:
            return ts[:n_out], ys[:n_out], ph[:n_out], dg[:n_out], int(status), n_imp
        return y.copy(), int(status), n_imp


# -- one periodic orbit -------------------------------------------------------------------------
@dataclass(frozen=True)
class Orbit:
    """A periodic orbit on the section V2' = 0 (SI units).

    y0: state at the section; period [s]; param/value: the parameter and its value;
    multipliers: the n - 1 nontrivial Floquet multipliers (Poincare map), largest modulus first;
    trivial_multiplier: the remaining eigenvalue of the monodromy (1 up to the numerical error);
    monodromy: M (n x n); jacobian: d(phi_T - y0)/d(y0 without V2', T, value) (n x n+1, SI);
    iterations: Newton iterations; measures: g_min, g_max, amplitude, peak_stress,
    peak_contact_force, n_impacts, Q_max.
    """
    y0: np.ndarray
    period: float
    param: str
    value: float
    multipliers: np.ndarray
    trivial_multiplier: complex
    monodromy: np.ndarray
    jacobian: np.ndarray
    iterations: int
    measures: dict

    @property
    def F0(self) -> float:
        """Fundamental frequency 1/T [Hz]."""
        return 1.0 / self.period

    @property
    def stable(self) -> bool:
        return bool(np.max(np.abs(self.multipliers)) < 1.0)


def _free(n: int) -> np.ndarray:
    """Indices of the state components that are unknowns on the section."""
    return np.array([i for i in range(n) if i != I_SECTION])


def jacobian(prob: OrbitProblem, y0, T, value, with_param: bool = True):
    """Residual phi_T(y0) - y0 and its finite-difference Jacobian.

    Returns (r, M, f, dp, status): M the full monodromy (n x n), f = d phi / dT, dp = d phi / d value
    (None unless ``with_param``).
    """
    n = len(y0)
    sc = prob.scales()
    yT, st, _ = prob.flow(y0, T, value)
    if st != 0:
        return None, None, None, None, st
    r = yT - y0
    M = np.empty((n, n))
    for j in range(n):
        h = FD_STEP * sc[j]
        y = y0.copy()
        y[j] += h
        yj, st, _ = prob.flow(y, T, value)
        if st != 0:
            return None, None, None, None, st
        M[:, j] = (yj - yT) / h
    hT = FD_STEP * T
    yj, st, _ = prob.flow(y0, T + hT, value)
    if st != 0:
        return None, None, None, None, st
    f = (yj - yT) / hT
    dp = None
    if with_param:
        hp = FD_STEP * max(abs(value), 1e-3)
        yj, st, _ = prob.flow(y0, T, value + hp)
        if st != 0:
            return None, None, None, None, st
        dp = (yj - yT) / hp
    return r, M, f, dp, 0


def floquet(M: np.ndarray, f: np.ndarray):
    """(nontrivial multipliers sorted by decreasing modulus, trivial multiplier) of the monodromy
    M with the flow f at the section point."""
    n = M.shape[0]
    e = np.zeros(n)
    e[I_SECTION] = 1.0
    P = (np.eye(n) - np.outer(f, e) / f[I_SECTION]) @ M
    idx = _free(n)
    mu = np.linalg.eigvals(P[np.ix_(idx, idx)])
    mu = mu[np.argsort(-np.abs(mu))]
    full = list(np.linalg.eigvals(M))
    for m in mu:                       # the monodromy's eigenvalue left over is the trivial one
        full.pop(int(np.argmin(np.abs(np.asarray(full) - m))))
    return mu, complex(full[0])


def measures(prob: OrbitProblem, y0, T, value) -> dict:
    """Gap extremes g_min, g_max [m], amplitude (half the peak-to-peak of the gap, as in
    ``measures.vibration_measures``) [m], peak contact stress [Pa] and force [N], peak throat flow
    Q_max [m2/s] and impacts over one period (samples every dt, extremes refined by a parabola
    through the three samples around them)."""
    ts, ys, ph, d, st, n_imp = prob.flow(y0, T, value, samples=True)
    g = d[:, 0]
    return {"g_min": -_peak(-g), "g_max": _peak(g), "amplitude": 0.5 * (_peak(g) + _peak(-g)),
            "peak_stress": _peak(d[:, 9]), "peak_contact_force": _peak(d[:, 8]),
            "Q_max": _peak(d[:, 4]), "n_impacts": n_imp}


def _peak(v: np.ndarray) -> float:
    k = int(np.argmax(v))
    if 0 < k < v.size - 1 and v[k] > 0 and v[k - 1] != 0 and v[k + 1] != 0:
        a, b, c = v[k - 1], v[k], v[k + 1]
        den = a - 2 * b + c
        if den < 0:
            return float(b - 0.25 * (a - c) ** 2 / den / 2)
    return float(v[k])


def make_orbit(prob, y0, T, value, iterations, r=None, M=None, f=None, dp=None) -> Orbit:
    if M is None:
        r, M, f, dp, st = jacobian(prob, y0, T, value)
        if st != 0:
            raise OrbitError(f"the orbit at {prob.param} = {value:.6g} blew up")
    mu, triv = floquet(M, f)
    idx = _free(len(y0))
    J = np.column_stack([(M - np.eye(len(y0)))[:, idx], f, dp if dp is not None else np.zeros(len(y0))])
    return Orbit(np.asarray(y0, float).copy(), float(T), prob.param, float(value), mu, triv, M, J,
                 int(iterations), measures(prob, y0, T, value))


def shoot(prob: OrbitProblem, y0, T: float, value: float, tol: float = 1e-8, max_iter: int = 12) -> Orbit:
    """Newton on the section map at a fixed parameter value, from the guess (y0, T).

    ``y0[I_SECTION]`` is set to zero (the section); ``tol`` bounds the residual in units of the
    state scales.  Raises OrbitError (one line) if Newton does not converge.
    """
    y = np.asarray(y0, dtype=float).copy()
    y[I_SECTION] = 0.0
    if not (np.isfinite(T) and T > 0):
        raise OrbitError(f"period guess T = {T!r} s is not allowed: must be finite and > 0")
    n = len(y)
    sc = prob.scales()
    idx = _free(n)
    for it in range(max_iter + 1):
        r, M, f, _, st = jacobian(prob, y, T, value, with_param=False)
        if st != 0:
            raise OrbitError(f"shooting at {prob.param} = {value:.6g} failed: the trial orbit blew up "
                             f"(iteration {it})")
        if np.max(np.abs(r / sc)) < tol:
            hp = FD_STEP * max(abs(value), 1e-3)
            yj, st, _ = prob.flow(y, T, value + hp)
            orb = make_orbit(prob, y, T, value, it, r, M, f, (yj - y - r) / hp if st == 0 else None)
            if orb.measures["amplitude"] < 1e-6 * prob.model.params.geometry.gap:
                raise OrbitError(f"shooting at {prob.param} = {value:.6g} converged to the static equilibrium, "
                                 "not to an orbit: start from a larger oscillation")
            return orb
        A = np.column_stack([(M - np.eye(n))[:, idx], f])
        try:
            dx = np.linalg.solve(A, -r)
        except np.linalg.LinAlgError:
            break
        # damp steps larger than a gap's worth
        big = np.max(np.abs(np.r_[dx[:-1] / sc[idx], dx[-1] / T * 20]))
        lam = min(1.0, 0.5 / big) if big > 0 else 1.0
        y[idx] += lam * dx[:-1]
        T += lam * dx[-1]
        if not (T > 0 and np.all(np.isfinite(y))):
            break
    raise OrbitError(f"shooting at {prob.param} = {value:.6g} did not converge in {max_iter} Newton "
                     f"iterations (residual {np.max(np.abs(r / sc)) if r is not None else float('nan'):.3g} "
                     "state scales): start from a settled run or closer to the branch")


def section_guess(ts, ys, g):
    """The last upward zero crossing of V2' with the glottis open (gap ``g`` above half its
    largest value: an impact can make V2' cross zero in contact too) in samples (ts, ys):
    (y0 on the section by linear interpolation, period from the previous such crossing [s])."""
    v = ys[:, I_SECTION]
    up = np.nonzero((v[:-1] < 0) & (v[1:] >= 0) & (g[:-1] > 0.5 * np.max(g)))[0]
    if up.size < 3:
        raise OrbitError("the settled run does not oscillate (fewer than 3 section crossings)")
    tc = ts[up] - v[up] * (ts[up + 1] - ts[up]) / (v[up + 1] - v[up])
    k = up[-1]
    a = -v[k] / (v[k + 1] - v[k])
    y = ys[k] + a * (ys[k + 1] - ys[k])
    return y, float(tc[-1] - tc[-2])


def orbit_from_run(prob: OrbitProblem, value: float, settle: float = 0.3, y_start=None) -> Orbit:
    """The orbit reached by a nonlinear run at ``value`` settled for ``settle`` seconds, refined by
    shooting.  ``y_start`` defaults to the static equilibrium plus a lift: 1e-6 m (flow inlet), 0.2
    gap (airway inlets, whose slower growth from a small lift does not settle in ``settle``)."""
    from .simulate import simulate

    model, U0 = prob.at(value)
    if model.inlet == "flow":
        # the fixed RK4 steps of the shooting's flow map (rtol = 0), not the error-controlled default
        fixed = model if model.params.numerics.rtol == 0 else Model.from_params(
            model.params.with_overrides({"rtol": 0.0}))
        ds = simulate(fixed, U0, settle, initial="equilibrium", perturbation=1e-6, y0=y_start)
        if ds.attrs["status"] != "ok":
            raise OrbitError(f"the settling run at {prob.param} = {value:.6g} failed: {ds.attrs['message']}")
        ts, g = ds.time.values, ds.gap.values
        ys = np.column_stack([ds[v].values for v in ("V1", "V2", "V1_dot", "V2_dot")])
    else:   # airway inlets: the run's full state (Q_in, P_sub) from the integrator itself
        from .airways import equilibrium_state

        y = y_start
        if y is None:
            y = equilibrium_state(model, U0)
            if y is None:
                raise OrbitError(f"no static equilibrium at {prob.param} = {value:.6g} to start the run from")
            y[1] += 0.2 * model.params.geometry.gap   # a large lift: onto the large orbit of a subcritical branch
        ts, ys, _, _, st, _ = prob.flow(y, settle, value, samples=True)
        if st != 0:
            raise OrbitError(f"the settling run at {prob.param} = {value:.6g} blew up")
        g = np.array([throat(a, b, model.geometry.coef)[0] for a, b in ys[:, :2]])
    half = ts > 0.5 * settle
    if np.ptp(g[half]) < 1e-3 * model.params.geometry.gap:
        raise OrbitError(f"the settling run at {prob.param} = {value:.6g} does not oscillate (it settles to the "
                         "static equilibrium): start above the threshold or from a given state")
    y0, T = section_guess(ts[half], ys[half], g[half])
    return shoot(prob, y0, T, value)


def hopf_guess(prob: OrbitProblem, U0_crit: float, V_eq, eps: float, y_eq=None):
    """A small orbit along the critical mode at the drive U0_crit (U0 [m/s], or P_lung [Pa] for
    the pressure inlet): (y0 on the section, T, the unit section direction of the mode in scaled
    coordinates, the equilibrium state).  ``eps`` is the mode's amplitude in state scales;
    ``y_eq`` the full equilibrium state of an airway inlet (found again if None)."""
    n = prob.n
    if prob.model.inlet == "flow":
        from .threshold import linearise

        lin = linearise(prob.model, U0_crit, V_guess=V_eq)
        lam = lin.eigenvalues[0]
        q = lin.modes[:, 0]
        q = np.r_[q, np.zeros(max(0, n - q.size))][:n]
        y_eq = np.zeros(n)                 # the equilibrium: displacements V_eq, rates zero
        y_eq[:len(lin.V_eq)] = lin.V_eq
    else:
        from .airways import leading_eigenvalue

        r = leading_eigenvalue(prob.model, U0_crit, None if y_eq is None else np.asarray(y_eq, float))
        if r is None:
            raise OrbitError(f"no static equilibrium at the Hopf point {prob.param} = {U0_crit:.6g}")
        lams, vec, y_eq = r
        lam, q = lams[0], vec[:, 0]
    sc = prob.scales()
    # choose the phase where Re(q e^{i th})[V2'] = 0 and V2 is smallest (widest opening)
    th = np.angle(q[I_SECTION]) if abs(q[I_SECTION]) > 0 else 0.0
    best = None
    for t in (np.pi / 2 - th, -np.pi / 2 - th):
        v = np.real(q * np.exp(1j * t))
        if best is None or v[1] < best[1]:
            best = v
    d = best / sc
    d /= np.linalg.norm(d)
    return y_eq + eps * d * sc, 2 * np.pi / abs(lam.imag), d, y_eq
