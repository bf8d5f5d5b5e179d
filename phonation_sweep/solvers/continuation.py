"""Pseudo-arclength continuation of periodic orbits in a named parameter, and special points.

Unknowns u = (section state without V2', period T, parameter p), each divided by a scale (the
state scales, T at the start, p at the start), so that one arclength unit is "a gap's worth".
Predictor: u_pred = u_k + ds tau_k with tau_k the unit null vector of the shooting Jacobian
(n x n+1) at the last orbit, oriented along the secant from the orbit before.  Corrector: Newton on
[phi_T(y0) - y0 = 0, tau_k . (u - u_pred) = 0] with the finite-difference Jacobian of
``orbits.jacobian``.  Step control: the step grows after a corrector that converged in at most two
iterations, shrinks after a slow one, and is halved and retried after a failure.

Start from the Hopf point (``start_from_hopf``: the small orbit along the critical mode whose
projection on the mode is fixed, its parameter free) or from any converged orbit (e.g.
``orbits.orbit_from_run``).

Special points along the branch (``special_points``):
- ``hopf``: the start at the Hopf point;
- ``fold``: the parameter component of the tangent changes sign (a fold of cycles: a nontrivial
  multiplier passes +1); located by a parabola through the three orbits around it;
- ``period_doubling``: a real multiplier passes -1 (prod(1 + mu) changes sign);
- ``torus``: a complex pair leaves or enters the unit circle (Neimark-Sacker);
- ``closure``: g_min passes the closure gap g_c (the first orbit whose flow stops for a while);
- ``grazing``: the minimum gap g_min passes zero (the first orbit that touches).
At ``closure`` and ``grazing`` the vector field switches, the branch has a kink and the step
control fails; the continuation then jumps along the tangent (``JUMPS``).
Points other than the fold are located by linear interpolation in arclength.
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field

import numpy as np

from .orbits import (FD_STEP, I_SECTION, Orbit, OrbitError, OrbitProblem, _free, hopf_guess, jacobian,
                     make_orbit)


#: arclength steps tried to jump over a kink of the branch when the step control has failed
JUMPS = (0.01, 0.03, 0.1, 0.2)
#: a stalled continuation whose last g_min is this close to g_closure (fraction of the gap) ends
#: at the corner of the branch there
CORNER_TOL = 5e-4
#: a step across a smooth fold (the parameter component of the tangent changes sign) longer than
#: this (scaled arclength) is halved and retried, so that the fold is bracketed by close orbits
FOLD_DS = 0.04
#: a step across g_closure is halved until the last orbit is this close (fraction of the gap)
CORNER_APPROACH = 1e-5


@dataclass
class Branch:
    """A continued branch of periodic orbits: ``orbits`` in order, their tangents ``tangents``
    (scaled unknowns), arclength ``s``, ``special`` points and the ``message`` why it stopped."""
    param: str
    orbits: list = field(default_factory=list)
    tangents: list = field(default_factory=list)
    s: list = field(default_factory=list)
    special: list = field(default_factory=list)
    message: str = ""
    hopf: dict | None = None
    wall_time: float = 0.0
    g_closure: float = 0.0
    corner: bool = False
    gap: float = 0.0
    joins: list = field(default_factory=list)


def _uscales(prob: OrbitProblem, T0: float, p0: float) -> np.ndarray:
    sc = prob.scales()
    return np.r_[sc[_free(prob.n)], T0, max(abs(p0), 1e-3)]


def _pack(orb_y, T, p, S):
    return np.r_[np.asarray(orb_y)[_free(len(orb_y))], T, p] / S


def _unpack(u, S, n):
    x = u * S
    y = np.zeros(n)
    y[_free(n)] = x[:n - 1]
    return y, x[n - 1], x[n]


def _tangent(J_si, sc, S, prev=None):
    """Unit null vector of the scaled Jacobian, oriented along ``prev``."""
    Js = (J_si / sc[:, None]) * S[None, :]
    t = np.linalg.svd(Js)[2][-1]
    if prev is not None and np.dot(t, prev) < 0:
        t = -t
    return t


def correct(prob: OrbitProblem, u_pred, tau, S, tol=1e-8, max_iter=6, J0=None):
    """Newton on the shooting equations plus tau . (u - u_pred) = 0; (Orbit, iterations) or
    (None, reason).

    ``J0``: a shooting Jacobian (n x n+1, SI: ``Orbit.jacobian`` of the last orbit) to start a
    quasi-Newton corrector from (``broyden_correct``; one integration of a period per iteration
    instead of n + 3); it falls back to Newton if it does not converge.
    """
    if J0 is not None:
        orb, it = broyden_correct(prob, u_pred, tau, S, J0, tol)
        if orb is not None:
            return orb, it
    n = prob.n
    sc = prob.scales()
    u = u_pred.copy()
    r_prev = np.inf
    for it in range(max_iter + 1):
        y, T, p = _unpack(u, S, n)
        if not (T > 0 and np.isfinite(p)):
            return None, "non-physical period or parameter"
        r, M, f, dp, st = jacobian(prob, y, T, p)
        if st != 0:
            return None, "trial orbit blew up"
        c = np.dot(tau, u - u_pred)
        rn = np.max(np.abs(r / sc))
        if it >= 2 and rn > 3 * r_prev:
            return None, "diverging corrector"
        r_prev = rn
        if rn < tol and abs(c) < 1e-6:
            return make_orbit(prob, y, T, p, it, r, M, f, dp), it
        J = np.column_stack([(M - np.eye(n))[:, _free(n)], f, dp])
        A = np.vstack([(J / sc[:, None]) * S[None, :], tau])
        du = _limited_step(A, np.r_[r / sc, c])
        if du is None:
            return None, "singular corrector"
        u = u + du
    return None, f"no convergence in {max_iter} iterations"


def _limited_step(A, F):
    """The corrector's step -A^-1 F in scaled unknowns, limited to 0.5 in its largest component
    (None for a singular A)."""
    try:
        du = np.linalg.solve(A, -F)
    except np.linalg.LinAlgError:
        return None
    big = np.max(np.abs(du))
    return du if big < 0.5 else du * 0.5 / big


#: iterations of the quasi-Newton corrector before it falls back to Newton
BROYDEN_ITER = 10


def broyden_correct(prob: OrbitProblem, u_pred, tau, S, J0, tol=1e-8):
    """Quasi-Newton corrector: the scaled Jacobian ``J0`` (of the last orbit) updated by Broyden's
    rank-one formula from the residuals alone, one integration of a period per iteration; the full
    finite-difference Jacobian is computed once, at the converged orbit (its multipliers and
    tangent).  The equations and tolerance are Newton's, so the orbit is the same to ``tol``.
    (Orbit, iterations) or (None, reason)."""
    n = prob.n
    sc = prob.scales()
    A = np.vstack([(np.asarray(J0, float) / sc[:, None]) * S[None, :], tau])
    u = u_pred.copy()
    F_old = None
    r_prev = np.inf
    for it in range(BROYDEN_ITER + 1):
        y, T, p = _unpack(u, S, n)
        if not (T > 0 and np.isfinite(p)):
            return None, "non-physical period or parameter"
        yT, st, _ = prob.flow(y, T, p)
        if st != 0:
            return None, "trial orbit blew up"
        r = yT - y
        F = np.r_[r / sc, np.dot(tau, u - u_pred)]
        rn = np.max(np.abs(F[:-1]))
        if it >= 2 and rn > 3 * r_prev:
            return None, "diverging corrector"
        r_prev = rn
        if rn < tol and abs(F[-1]) < 1e-6:
            r, M, f, dp, st = jacobian(prob, y, T, p)
            if st != 0:
                return None, "trial orbit blew up"
            return make_orbit(prob, y, T, p, it, r, M, f, dp), it
        if F_old is not None:       # Broyden's update of the shooting rows (the last row is exact)
            dF = F - F_old
            A[:-1] += np.outer(dF[:-1] - A[:-1] @ du, du) / np.dot(du, du)
        du = _limited_step(A, F)
        if du is None:
            return None, "singular corrector"
        u = u + du
        F_old = F
    return None, f"no convergence in {BROYDEN_ITER} quasi-Newton iterations"


def start_from_hopf(prob: OrbitProblem, U0_crit: float, V_eq, eps: float = 0.05,
                    y_eq=None) -> tuple[Orbit, np.ndarray, np.ndarray]:
    """The first orbit near a Hopf point at the drive U0_crit (parameter ``U0``, or ``P_lung`` for
    the pressure inlet): (orbit, its tangent, scales of the unknowns).  ``eps``: the orbit's
    projection on the critical mode, in state scales; ``y_eq``: the airway inlets' full
    equilibrium state."""
    if not prob.is_drive:
        raise OrbitError(f"a start from the Hopf point needs the inlet's drive as parameter, not {prob.param}")
    y_guess, T0, d, y_eq = hopf_guess(prob, U0_crit, V_eq, eps, y_eq)
    S = _uscales(prob, T0, U0_crit)
    n = prob.n
    sc = prob.scales()
    free = _free(n)
    tau = np.r_[d[free] * sc[free] / S[:n - 1], 0.0, 0.0]
    tau /= np.linalg.norm(tau)
    u_pred = _pack(y_guess, T0, U0_crit, S)
    orb, it = correct(prob, u_pred, tau, S, max_iter=10)
    if orb is None:
        raise OrbitError(f"the first orbit at the Hopf point U0 = {U0_crit:.6g} m/s did not converge ({it})")
    t = _tangent(orb.jacobian, sc, S, tau)
    return orb, t, S


def continue_branch(prob: OrbitProblem, start: Orbit, tangent=None, S=None, p_min: float = 0.0,
                    p_max: float = np.inf, max_points: int = 60, ds: float = 0.05, ds_min: float = 1e-4,
                    ds_max: float = 0.4, direction: int = 1, progress: bool = False,
                    time_limit: float = np.inf, quasi_newton: bool = False,
                    stop_after_fold_at: float | None = None) -> Branch:
    """Continue the branch through ``start`` while the parameter stays in [p_min, p_max].

    ``tangent``: the start's tangent in scaled unknowns (computed from its Jacobian if None,
    ``direction`` +1 towards growing parameter, -1 towards falling).  ``quasi_newton``: correct
    each orbit by ``broyden_correct`` from the last orbit's Jacobian (about half the integrations
    of Newton per orbit; Newton is the fallback).  ``stop_after_fold_at``: stop once the branch
    has passed a smooth fold and its parameter has come back up to this value (or the fold lies
    at or above it): what a study needs of the branch (the fold and the orbit at one value).
    """
    if not p_min < p_max:
        raise OrbitError(f"the parameter range [{p_min:g}, {p_max:g}] is empty: need min < max")
    wall0 = time.perf_counter()
    n = prob.n
    sc = prob.scales()
    if S is None:
        S = _uscales(prob, start.period, start.value)
    if tangent is None:
        tangent = _tangent(start.jacobian, sc, S)
        if np.sign(tangent[-1]) != np.sign(direction):
            tangent = -tangent
    br = Branch(prob.param, [start], [tangent], [0.0], g_closure=prob.gc,
                gap=prob.model.params.geometry.gap)
    # the flow inlet's closure is a corner of the branch (the imposed flow stops abruptly); with an
    # airway inlet the flow falls to zero by itself as the glottis closes, and the branch is crossed
    corners = prob.model.inlet == "flow"
    u = _pack(start.y0, start.period, start.value, S)
    tau = tangent
    msg = f"reached {max_points} orbits"
    fold_value = None
    quick, slow = (5, 8) if quasi_newton else (2, 5)
    while len(br.orbits) < max_points:
        if time.perf_counter() - wall0 > time_limit:
            msg = f"time limit of {time_limit:g} s reached"
            break
        gc = br.g_closure
        g_old = br.orbits[-1].measures["g_min"] - gc
        at_corner = corners and abs(g_old) < CORNER_TOL * br.gap
        corner_msg = (f"corner at the closure gap: g_min reaches g_closure at {prob.param} = "
                      f"{br.orbits[-1].value:.6g}")
        J0 = br.orbits[-1].jacobian if quasi_newton else None
        orb, info = correct(prob, u + ds * tau, tau, S, J0=J0)
        if orb is None:
            ds *= 0.4
            if ds >= ds_min:
                continue
            if at_corner:
                msg, br.corner = corner_msg, True
                break
            # a kink of the branch (the orbit starts to touch: the vector field switches there):
            # jump over it along the tangent
            for ds in JUMPS:
                orb, info = correct(prob, u + ds * tau, tau, S, J0=J0)
                if orb is not None:
                    break
            if orb is None:
                msg = f"the corrector failed at {prob.param} = {br.orbits[-1].value:.6g} ({info})"
                break
        g_new = orb.measures["g_min"] - gc
        if corners and g_old * g_new < 0:
            # the step crosses the closure gap, where the flow force switches off: the branch has
            # a corner there (a non-smooth fold); approach it, never cross it
            if abs(g_old) < CORNER_APPROACH * br.gap or ds < ds_min:
                msg, br.corner = corner_msg, True
                break
            ds *= 0.5
            continue
        u_new = _pack(orb.y0, orb.period, orb.value, S)
        # orient along the secant, not the old tangent: after a jump over a corner of the branch
        # (a non-smooth fold at closure or contact grazing) the tangent turns by more than 90 deg
        t_new = _tangent(orb.jacobian, sc, S, u_new - u)
        if t_new[-1] * tau[-1] < 0 and ds > FOLD_DS and not at_corner:
            ds *= 0.5         # a fold inside the step: bracket it by closer orbits
            continue
        if t_new[-1] * tau[-1] < 0 and fold_value is None:
            fold_value = orb.value
        br.orbits.append(orb)
        br.tangents.append(t_new)
        br.s.append(br.s[-1] + float(np.linalg.norm(u_new - u)))
        u, tau = u_new, t_new
        ds = min(ds * 1.6, ds_max) if info <= quick else (ds * 0.6 if info >= slow else ds)
        ds = max(ds, ds_min)
        if progress:
            print(f"  orbit {len(br.orbits):3d}: {prob.param} = {orb.value:.5g}, F0 = {orb.F0:.5g} Hz, "
                  f"amplitude = {orb.measures['amplitude'] * 1e3:.4g} mm, |mu|max = "
                  f"{np.max(np.abs(orb.multipliers)):.4g} ({time.perf_counter() - wall0:.1f} s)", file=sys.stderr)
        if not p_min <= orb.value <= p_max:
            msg = f"left the range [{p_min:g}, {p_max:g}] at {prob.param} = {orb.value:.6g}"
            break
        if stop_after_fold_at is not None and fold_value is not None and \
                (orb.value >= stop_after_fold_at or fold_value >= stop_after_fold_at):
            msg = f"passed the fold and reached {prob.param} = {orb.value:.6g} (requested {stop_after_fold_at:.6g})"
            break
        if orb.measures["amplitude"] < 1e-3 * prob.model.params.geometry.gap and len(br.orbits) > 3:
            msg = f"the orbit shrank to zero at {prob.param} = {orb.value:.6g} (a Hopf point)"
            break
    br.message = msg
    br.wall_time = time.perf_counter() - wall0
    br.special = special_points(br)
    return br


def hopf_drive(prob: OrbitProblem, threshold) -> float:
    """The drive at the threshold's Hopf point: U0_crit [m/s], or P_lung_crit [Pa] (pressure inlet)."""
    return float(threshold.P_lung_crit if prob.param == "P_lung" else threshold.U0_crit)


def branch_from_hopf(prob: OrbitProblem, threshold, p_min=0.0, p_max=np.inf, eps=0.05, **kw) -> Branch:
    """The branch that starts at the threshold's Hopf point (a ThresholdResult with status ok and
    kind flutter)."""
    if getattr(threshold, "status", "") != "ok" or getattr(threshold, "kind", "") != "flutter":
        raise OrbitError(f"no Hopf point to start from: the threshold search gave status "
                         f"{getattr(threshold, 'status', '?')}, kind {getattr(threshold, 'kind', '?')} "
                         f"({getattr(threshold, 'message', '')})")
    y_eq = threshold.extra.get("y_eq") if prob.model.inlet != "flow" else None
    orb, t, S = start_from_hopf(prob, hopf_drive(prob, threshold), threshold.V_eq, eps, y_eq)
    br = continue_branch(prob, orb, t, S, p_min, p_max, **kw)
    br.hopf = {"U0_crit": threshold.U0_crit, "f_crit": threshold.f_crit, "lyapunov": threshold.lyapunov,
               "criticality": threshold.criticality, "drive_crit": hopf_drive(prob, threshold)}
    br.special = special_points(br)
    return br


def join(first: Branch, second: Branch, S) -> Branch:
    """``first`` followed by ``second`` walked backwards (both ending at the same corner)."""
    br = Branch(first.param, list(first.orbits) + second.orbits[::-1],
                list(first.tangents) + [-t for t in second.tangents[::-1]], [0.0],
                message=f"{first.message}; {second.message}", hopf=first.hopf,
                wall_time=first.wall_time + second.wall_time, g_closure=first.g_closure, gap=first.gap,
                corner=first.corner and second.corner, joins=[len(first.orbits) - 1])
    us = [_pack(o.y0, o.period, o.value, S) for o in br.orbits]
    for a, b in zip(us[:-1], us[1:]):
        br.s.append(br.s[-1] + float(np.linalg.norm(b - a)))
    br.special = special_points(br)
    return br


def bifurcation_branch(prob: OrbitProblem, threshold, p_min: float, p_max: float, run_value=None,
                       max_points: int = 80, eps: float = 0.05, progress: bool = False,
                       quasi_newton: bool = False) -> Branch:
    """The whole branch of period-one orbits from the Hopf point to ``p_max``.

    From the Hopf point the continuation stops at the corner where the orbit first reaches the
    closure gap; the branch beyond the corner is then continued down from the orbit of a settled
    run at ``run_value`` (default ``p_max``) to the same corner, and the two pieces are joined.
    ``quasi_newton``: the corrector of ``broyden_correct`` (see ``continue_branch``).
    """
    from .orbits import orbit_from_run

    if not p_min < p_max:
        unit = "Pa" if prob.param == "P_lung" else "m/s"
        raise OrbitError(f"the {prob.param} range [{p_min:g}, {p_max:g}] {unit} is empty: "
                         f"need {prob.param}_min < {prob.param}_max")
    a = branch_from_hopf(prob, threshold, p_min, p_max, eps=eps, max_points=max_points, progress=progress,
                         quasi_newton=quasi_newton)
    if not a.corner:
        return a
    v = p_max if run_value is None else run_value
    if not np.isfinite(v) or v <= hopf_drive(prob, threshold):
        return a
    o = orbit_from_run(prob, v)
    S = _uscales(prob, a.orbits[0].period, a.orbits[0].value)
    b = continue_branch(prob, o, S=S, p_min=p_min, p_max=np.inf, direction=-1, max_points=max_points,
                        progress=progress, quasi_newton=quasi_newton)
    if not b.corner:
        a.message += f"; the branch from the run at {v:g} did not reach the corner ({b.message})"
        return a
    return join(a, b, S)


# -- special points ---------------------------------------------------------------------------
def _interp(br, i, a):
    """Values at the fraction ``a`` between orbits i and i+1."""
    o1, o2 = br.orbits[i], br.orbits[i + 1]
    lin = lambda x1, x2: float(x1 + a * (x2 - x1))
    return {"value": lin(o1.value, o2.value), "F0": lin(o1.F0, o2.F0),
            "amplitude": lin(o1.measures["amplitude"], o2.measures["amplitude"]),
            "g_min": lin(o1.measures["g_min"], o2.measures["g_min"]), "index": i}


def _cross(f1, f2):
    return f1 / (f1 - f2) if f1 != f2 else 0.5


def nearest_one(orb: Orbit) -> complex:
    """The nontrivial multiplier nearest +1."""
    mu = orb.multipliers
    return complex(mu[int(np.argmin(np.abs(mu - 1.0)))])


def special_points(br: Branch) -> list[dict]:
    out = []
    o = br.orbits
    if br.hopf is not None and o:
        out.append({"kind": "hopf", "value": o[0].value, "F0": o[0].F0,
                    "amplitude": o[0].measures["amplitude"], "g_min": o[0].measures["g_min"], "index": 0})
    for i in range(len(o) - 1):
        t1, t2 = br.tangents[i][-1], br.tangents[i + 1][-1]
        if t1 * t2 < 0:
            d = _interp(br, i, _cross(t1, t2))
            d["smooth"] = i not in br.joins and i + 1 not in br.joins
            j = min(max(i, 1), len(o) - 2) if len(o) >= 3 and d["smooth"] else None
            if not d["smooth"]:      # a corner: the smaller of the two ends
                d["value"] = min(o[i].value, o[i + 1].value)
            if j is not None:    # parabola p(s) through three orbits around the fold
                s = np.array(br.s[j - 1:j + 2])
                p = np.array([x.value for x in o[j - 1:j + 2]])
                c = np.polyfit(s - s[1], p, 2)
                if c[0] != 0:
                    sx = -c[1] / (2 * c[0])
                    if abs(sx) <= (s[2] - s[0]):
                        d["value"] = float(np.polyval(c, sx))
            d["kind"] = "fold"
            d["multipliers_nearest_one"] = [nearest_one(o[i]), nearest_one(o[i + 1])]
            out.append(d)
        pd1 = float(np.real(np.prod(1 + o[i].multipliers)))
        pd2 = float(np.real(np.prod(1 + o[i + 1].multipliers)))
        if pd1 * pd2 < 0:
            out.append({**_interp(br, i, _cross(pd1, pd2)), "kind": "period_doubling"})
        c1 = _complex_outside(o[i])
        c2 = _complex_outside(o[i + 1])
        if c1 != c2:
            out.append({**_interp(br, i, 0.5), "kind": "torus"})
        g1, g2 = o[i].measures["g_min"], o[i + 1].measures["g_min"]
        if g1 * g2 < 0:
            out.append({**_interp(br, i, _cross(g1, g2)), "kind": "grazing"})
        gc = br.g_closure
        if (g1 - gc) * (g2 - gc) < 0:
            out.append({**_interp(br, i, _cross(g1 - gc, g2 - gc)), "kind": "closure"})
    return _flag_near_corner(br, out)


def _flag_near_corner(br: Branch, points: list[dict], width: float = 0.02) -> list[dict]:
    """Mark multiplier events (period doubling, torus) whose g_min lies within ``width`` x gap of
    g_closure: there the section map is nearly non-smooth and its finite-difference multipliers
    are unreliable (the trivial multiplier drifts by several per cent)."""
    for p in points:
        p["near_corner"] = bool(p["kind"] in ("period_doubling", "torus") and br.g_closure > 0
                                and abs(p["g_min"] - br.g_closure) < width * br.gap)
    return points


def _complex_outside(orb: Orbit) -> int:
    mu = orb.multipliers
    return int(np.sum((np.abs(mu) > 1) & (np.abs(mu.imag) > 1e-9)))
