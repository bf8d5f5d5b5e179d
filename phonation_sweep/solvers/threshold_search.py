"""The compiled threshold search: growth rate at one U0 and the fast bracketing that finds U0_crit.

``_growth(U0, ...)`` is the largest real part of the eigenvalues of the 4x4 state matrix about the
static equilibrium at U0: for the reference search central differences of the compiled right-hand
side (as ``linearise``), for the fast one the analytic Jacobian (``physics/jacobian.py``; forward
differences where it is not derived), which also serves Newton's and Broyden's 2x2 block.

``_find_fast`` returns what the reference search ``threshold._find`` (a scan of the fixed lattice
U0_lo + k scan_step, then bisection to ``tol``) returns, with about a third of its eigen-solves:

* the equilibrium is continued in U0 with a secant predictor (Newton then needs fewer steps),
  solved by Broyden's method from the last state matrix's block, else by Newton with the
  analytic block; the last iterate's analytic matrix is the state matrix (no further pass);
* the scan visits the same lattice but skips lattice points where the linear extrapolation of
  max Re lambda through the last two points puts the crossing further ahead (at most
  ``max_stride`` points at a time; half as many where max Re lambda is falling and on the
  first step); a crossing found after a skip is located by regula falsi
  (Illinois) and mapped back to the lattice interval the plain scan would have stopped in;
* the bisection on that interval is replayed: a midpoint outside the regula falsi bracket of the
  root is decided without an eigen-solve (stable below the root, unstable above), one inside it
  is evaluated as the reference does.  The result is the reference's midpoint, so U0_crit agrees
  with it to rounding wherever max Re lambda crosses zero once inside the interval found.

A lattice point where the equilibrium is lost (fold, closure) is never skipped over: such a
stride is redone one lattice step at a time; the strides after it stop short of the point lost
(each failed stride costs Newton's 40 damped iterations), which that point's own lattice step then
asks the reference's Newton about.  What a skip can miss is an instability window narrower than
``max_stride`` scan steps that the reference's scan resolves; ``benchmarks/bench_threshold.py`` and
the slow test in ``tests/test_threshold_fast.py`` compare both searches over a grid.

Folds of the static branch (divergence; where the right-hand side's analytic Jacobian is derived):

* where Newton loses the equilibrium (the reference's verdict, code 1: no convergence, not a
  closure), or a stride's Broyden/Newton does, the fold is located from the last stable lattice
  point a: ``equilibrium._static_fold``, Newton on the extended system r(V, U0) = 0,
  det(dr/dV) = 0 (r the accelerations at rest velocity), from (V(a), a); on the sweep benchmark's
  map it converged at every fold point from up to 1 m/s below in about 7 steps;
* U0_crit is that fold, to rounding, instead of the bisection's midpoint: the reference bisects
  Newton's verdicts, which fail not only beyond the fold but also in a stretch below it (the
  block d(V'')/dV is nearly singular there and rounding keeps Newton's steps above its 1e-12
  test), so its U0_crit lies at most tol/2 above the fold and below it by tol/2 plus that
  stretch.  Measured with tol 1e-4 m/s at the 297 fold points of the 50 x 50 grid and the 326 of
  studies/default.toml: at most 2.2e-4 m/s apart (5.0e-5 relative, a tenth of the 0.05 %
  accuracy row), median 2.5e-5; wherever the reference lies below the fold, an equilibrium
  exists halfway between them, and none 1e-6 m/s past the fold (at all but one of the 623
  points): the fold is the closer of the two to the branch's turning point;
* the fold is checked: half a ``tol`` below it the branch must still be stable, by Newton from
  the fold's normal-form predictor V_f + (V(a) - V_f) sqrt((U_f - U0) / (U_f - a)) with the
  analytic Jacobian and a 1e-9 step test (``_growth``'s ``broyden`` 3), and its equilibrium
  must approach V_f as that square root (4 times the ratio at a allowed); otherwise (a flutter
  onset just below the fold, a fold of another branch) the whole search is redone without folds,
  i.e. as before (one point in the 400 of the sweep benchmark's map);
* the first lattice point at or past a located fold is lost without asking Newton (its 40
  iterations were most of a fold point's cost), and a fold is located before a stride fails
  where det(d(V'')/dV), which falls as the square root of the distance to a fold, extrapolated
  from the last two lattice points puts one within two strides;
* a closure (code 2: the equilibrium closes the glottis) is bisected as before, so folds and
  closures keep the reference's verdicts (the same status at every point of both grids).
  A fold point costs about 180 right-hand-side equivalents instead of 1200.

The eigen-solve: the state matrix [[0, I], [A, B]]'s leading eigenvalue from its characteristic
quartic (``leading_root.py``, Ferrari's formula and two Newton polishes, checked against the
quartic's coefficients; LAPACK's ``eigvals`` where the check fails) in the fast search, about 1 us
instead of 15-20 us of numba's complex ``eigvals``; the reference keeps ``eigvals``.

Compile time: every compiled function that calls the right-hand side links and optimises its
own copy of it, so the equilibria, ``_rate`` and the Jacobian are inlined (``inline="always"``)
into ``_growth``, the one compiled function between the searches and the right-hand side (both
searches share it: Newton or Broyden equilibria by a flag), and the bisection and refinement into
the search kernels.  Measured with an empty cache (load ~13): this search compiled in 25 CPU s,
the reference's in 19 (13 before the inlining); a finer split compiled slower still.  Half of that
was a second copy of ``_growth`` (``broyden`` passed as the literals True and False) and of the
whole right-hand side below it (``_rate`` passing the literal ``phase=1``): ``@kernel``
(``physics/kernel.py``) compiles one specialisation per kernel, and the flag is a runtime branch.
Since then the right-hand side ``evaluate``, ``_equilibrium`` and ``_growth`` are
``@kernel(by_address=True)``: compiled once and called by symbol, not linked into each caller, so
Newton is no longer inlined (``_equilibrium_broyden``, ``_rate`` and the Jacobian still are).
The fold locator ``_static_fold`` is inlined into ``_growth`` too (its ``broyden`` 4), which links
the analytic Jacobian already, rather than compiled on its own with a second copy of it.
"""
from __future__ import annotations

import numpy as np
from ..physics.kernel import njit

from ..physics.jacobian import derived_for, rate_jacobian
from ..physics.kernel import kernel
from ..physics.model import D_SIZE
from .equilibrium import _equilibrium, _equilibrium_broyden, _equilibrium_exact, _rate, _static_fold
from .leading_root import leading_root


#: how ``_jacobian`` makes the state matrix: central differences (the reference search), forward
#: differences, or analytic (``physics/jacobian.py``; forward differences where it is not derived)
CENTRAL, FORWARD, ANALYTIC = 0, 1, 2


@njit(cache=True, inline="always")
def _jacobian(U0, V1, V2, H0, scales, m, res, Hbuf, pbuf, how=CENTRAL):
    """The 4x4 state matrix about (V1, V2, 0, 0) at U0: central differences (step 1e-5 scale,
    8 right-hand sides: the reference search), with ``how`` FORWARD forward differences from the
    rate at (V1, V2, 0, 0) (step 1e-6 scale, 5 right-hand sides), with ANALYTIC the rate and
    ``rate_jacobian`` (about 2.7 right-hand sides' cost; the fast search).  Forward differences
    move max Re lambda by about 1e-4 1/s near a threshold (|lambda| ~ 900 1/s), i.e. U0_crit by
    about 1e-6 m/s, a hundredth of the default ``tol``; central ones are good to about 1e-7 of
    a column, the analytic matrix to rounding."""
    y = np.zeros(4)
    y[0] = V1
    y[1] = V2
    dp = np.empty(4)
    dm = np.empty(4)
    J = np.empty((4, 4))
    forward = how != CENTRAL
    if forward:
        _rate(y, U0, H0, m, res, Hbuf, pbuf, dm)
        if how == ANALYTIC:
            fl, x, a_rest, phi, Phi, c, M, B, K, ct, aw = m
            if rate_jacobian(y, 0.0, fl, x, phi, Phi, c, M, B, K, ct, aw, res, Hbuf, dm, U0 * H0, 0.0, J):
                return J
    for j in range(4):
        if forward:
            hstep = 1e-6 * scales[j]
            yj = y[j]
            y[j] = yj + hstep
            _rate(y, U0, H0, m, res, Hbuf, pbuf, dp)
            y[j] = yj
            hstep = (yj + hstep) - yj     # the step actually taken
            for i in range(4):
                J[i, j] = (dp[i] - dm[i]) / hstep
        else:
            hstep = 1e-5 * scales[j]
            y[j] += hstep
            _rate(y, U0, H0, m, res, Hbuf, pbuf, dp)
            y[j] -= 2 * hstep
            _rate(y, U0, H0, m, res, Hbuf, pbuf, dm)
            y[j] += hstep
            for i in range(4):
                J[i, j] = (dp[i] - dm[i]) / (2 * hstep)
    return J


@kernel(by_address=True)
def _growth(U0, V1, V2, H0, scales, m, res, Hbuf, pbuf, J2, broyden, how_):
    """(max Re lambda, its Im, V1, V2, code) at U0 starting the equilibrium from (V1, V2);
    ``code`` as in _equilibrium; ``how_``: the state matrix analytic (ANALYTIC, the fast search),
    by forward differences (FORWARD, where the analytic one is not derived; redone by central ones
    where |max Re lambda| < 1e-5 |lambda|, so that every sign that decides the bracketing is the
    reference's) or by central ones (CENTRAL, the reference).  ``broyden`` 1: the equilibrium by
    ``_equilibrium_broyden`` from the 2x2 block ``J2`` of a nearby state matrix (NaN: none yet),
    where that fails by Newton with the analytic Jacobian (``_equilibrium_exact``, ANALYTIC only;
    both leave the state matrix of their last iterate, so none is made again), and ``J2`` is
    updated in place with this state matrix's block; whatever fails there is redone by
    ``_equilibrium``, so that a lost equilibrium is always the reference's verdict; ``broyden`` 2
    as 1 without that redo (the caller redoes a failure from the reference's own start); 3 (next to
    a fold, ANALYTIC only) Newton with the analytic Jacobian alone, converged at a step below 1e-9
    of the scales (rounding keeps the steps above 1e-12 there), no redo; 4 no growth rate but the
    fold of the static branch from (V1, V2) at U0, ``equilibrium._static_fold``'s (U_f, 0, V1, V2,
    code), hosted here so that it links no second copy of the analytic Jacobian.
    ``broyden`` 0: ``_equilibrium`` (the reference search)."""
    if broyden == 4:    # the fold located from (V1, V2) at U0 (in this kernel: no compiled copy of its own)
        Uf, W1, W2, fcode = _static_fold(U0, V1, V2, H0, scales[0], scales[1], m, res, Hbuf, pbuf)
        return Uf, 0.0, W1, W2, fcode
    exact = how_ == ANALYTIC and derived_for(m[0], m[10])
    how = FORWARD if how_ == ANALYTIC and not exact else how_
    J = np.empty((4, 4))
    filled = False          # J holds the state matrix already (from the equilibrium's last iterate)
    code = 1
    W1, W2 = V1, V2
    if (broyden == 1 or broyden == 2) and np.isfinite(J2[0, 0]):
        W1, W2, code, filled = _equilibrium_broyden(U0, V1, V2, H0, scales[0], scales[1], m, res, Hbuf, pbuf, J2,
                                                    J, exact)
    if code != 0 and broyden != 0 and exact:
        W1, W2, code = _equilibrium_exact(U0, V1, V2, H0, scales[0], scales[1], m, res, Hbuf, pbuf, J,
                                          1e-9 if broyden == 3 else 1e-12)
        filled = code == 0
    if code != 0 and broyden < 2:       # Newton of the reference: its verdict on a lost equilibrium
        W1, W2, code = _equilibrium(U0, V1, V2, H0, scales[0], scales[1], m, res, Hbuf, pbuf)
        filled = False
    V1, V2 = W1, W2
    if code != 0:
        return np.nan, 0.0, V1, V2, code
    s = w = 0.0
    for _ in range(2):      # one call site: the Jacobian is inlined once
        if not filled:
            J = _jacobian(U0, V1, V2, H0, scales, m, res, Hbuf, pbuf, how)
        filled = False
        s, w = _leading(J, how_ != CENTRAL)
        # close to a crossing the sign of max Re lambda decides: there the central differences
        # (forward ones are off by up to ~1e-6 |lambda|; this margin is 10 times that)
        if how != FORWARD or abs(s) >= 1e-5 * np.sqrt(s * s + w * w):
            break
        how = CENTRAL
    if broyden != 0:
        for i in range(2):      # element by element: a slice copy compiles numba's shape-error formatting
            for j in range(2):
                J2[i, j] = J[2 + i, j]
    return s, w, V1, V2, 0


@njit(cache=True, inline="always")
def _leading(J, quartic):
    """(Re, |Im|) of the eigenvalue of J with the largest real part; with ``quartic`` (the fast
    search) from the characteristic quartic where J's upper rows are exactly [0, I]
    (``leading_root.py``), else (and where its check fails) by LAPACK's ``eigvals``."""
    if quartic and J[0, 2] == 1.0 and J[1, 3] == 1.0 and J[0, 0] == 0.0 and J[0, 1] == 0.0 and J[0, 3] == 0.0 \
            and J[1, 0] == 0.0 and J[1, 1] == 0.0 and J[1, 2] == 0.0:
        s, w, ok = leading_root(J)
        if ok:
            return s, w
    lam = np.linalg.eigvals(J.astype(np.complex128))
    k = 0
    for i in range(4):
        if lam[i].real > lam[k].real:
            k = i
    return lam[k].real, abs(lam[k].imag)


@njit(cache=True, inline="always")
def _bisect(a, b, Va1, Va2, why, tol, H0, scales, m, res, Hbuf, pbuf, J2, fw):
    """The reference bisection of [a, b] (stable at a with equilibrium (Va1, Va2); unstable or no
    open equilibrium at b, ``why`` its code) and the final evaluation at the midpoint (Newton
    equilibria; ``J2`` is only passed through)."""
    while b - a > tol:
        c = 0.5 * (a + b)
        s, w, Vc1, Vc2, code = _growth(c, Va1, Va2, H0, scales, m, res, Hbuf, pbuf, J2, 0, fw)
        if code == 0 and s <= 0:
            a = c
            Va1, Va2 = Vc1, Vc2
        else:
            b = c
            why = code
    return _conclude(0.5 * (a + b), why, Va1, Va2, 0, H0, scales, m, res, Hbuf, pbuf, J2, fw)


@njit(cache=True, inline="always")
def _conclude(c, why, V1, V2, broyden, H0, scales, m, res, Hbuf, pbuf, J2, fw):
    """The final evaluation at the last midpoint ``c`` from the stable side's equilibrium (V1, V2):
    (status, U0_crit, omega, V1, V2) as the searches return them (``why``: the code met on the
    unstable side, 0 for a sign change of max Re lambda)."""
    s, w, W1, W2, code = _growth(c, V1, V2, H0, scales, m, res, Hbuf, pbuf, J2, broyden, fw)
    if why != 0 or code != 0:
        return (4 if why == 2 or code == 2 else 2), c, 0.0, V1, V2
    return 1, c, w, W1, W2


@njit(cache=True, inline="always")
def _start(U0_lo, step, H0, scales, m, res, Hbuf, pbuf, J2, broyden, fw):
    """The equilibrium continued from rest up to U0_lo and the growth rate there: (status, s, w,
    V1, V2) with status -1 (stable at U0_lo: search on), 2 or 4 (no open equilibrium), 3
    (unstable already); w is 0 unless status is 3."""
    V1 = 0.0
    V2 = 0.0
    U = min(U0_lo, step)
    while U < U0_lo:
        V1, V2, code = _equilibrium(U, V1, V2, H0, scales[0], scales[1], m, res, Hbuf, pbuf)
        U += step
    s, w, V1, V2, code = _growth(U0_lo, V1, V2, H0, scales, m, res, Hbuf, pbuf, J2, broyden, fw)
    if code != 0:
        return (2 if code == 1 else 4), s, 0.0, V1, V2
    if s > 0:
        return 3, s, w, V1, V2
    return -1, s, 0.0, V1, V2


@njit(cache=True, inline="always")
def _lattice_next(a, step, hi):
    """The reference scan's next lattice point after ``a`` (the same floating-point sum)."""
    return min(a + step, hi)


@kernel
def _find_fast(U0_lo, U0_hi, step, tol, H0, scales, m, n_grid, max_stride):
    """Same result as ``threshold._find`` (status, U0_crit, omega, V1, V2); see the module docstring."""
    res = np.zeros(D_SIZE)
    Hbuf = np.empty(n_grid)
    pbuf = np.empty((4, n_grid))
    fw = ANALYTIC                     # the state matrix: analytic (forward differences where not derived)
    folds = derived_for(m[0], m[10])  # a lost equilibrium located as a fold (``_static_fold``: analytic)
    for attempt in range(2):          # the second without folds, where the first's fold was not this branch's
        J2 = np.full((2, 2), np.nan)  # the last state matrix's block d(V'')/dV, for the equilibria
        out = _scan(U0_lo, U0_hi, step, tol, H0, scales, m, res, Hbuf, pbuf, J2, fw, max_stride,
                    folds and attempt == 0)
        if out[0] >= 0:
            break
    return out


@njit(cache=True, inline="always")
def _fold_above(a, Va1, Va2, H0, scales, m, res, Hbuf, pbuf, J2):
    """The fold of the static branch through (Va1, Va2) at ``a`` if ``_static_fold`` finds one
    above ``a`` with the glottis open: (U_f, V1, V2); (inf, 0, 0) otherwise."""
    Uf, _, Vf1, Vf2, code = _growth(a, Va1, Va2, H0, scales, m, res, Hbuf, pbuf, J2, 4, ANALYTIC)
    if code == 0 and Uf > a:
        return Uf, Vf1, Vf2
    return np.inf, 0.0, 0.0


@njit(cache=True, inline="always")
def _at_fold(a, sa, Va1, Va2, Uf, Vf1, Vf2, tol, H0, scales, m, res, Hbuf, pbuf, J2, fw):
    """The threshold at the fold U_f (equilibrium (Vf1, Vf2)) located above the stable lattice point
    a (max Re lambda ``sa``, equilibrium (Va1, Va2)): (2, U_f, 0, Vf1, Vf2) where the branch is
    still stable half a ``tol`` below the fold and its equilibrium there approaches (Vf1, Vf2) as
    the square root of the distance to U_f (a fold's normal form; 4 times the ratio at a
    allowed), i.e. the fold is this branch's; otherwise status -1 (the caller searches again
    without locating folds)."""
    c = Uf - 0.5 * tol
    if c <= a:
        return (2 if sa <= 0 else -1), Uf, 0.0, Vf1, Vf2
    t = np.sqrt((Uf - c) / (Uf - a))
    s, w, V1, V2, code = _growth(c, Vf1 + t * (Va1 - Vf1), Vf2 + t * (Va2 - Vf2), H0, scales, m, res, Hbuf, pbuf,
                                 J2, 3, fw)
    e_a = abs(Va1 - Vf1) / scales[0] + abs(Va2 - Vf2) / scales[1]
    e_c = abs(V1 - Vf1) / scales[0] + abs(V2 - Vf2) / scales[1]
    if code == 0 and s <= 0 and e_c <= 4.0 * t * e_a:
        return 2, Uf, 0.0, Vf1, Vf2
    return -1, Uf, 0.0, Vf1, Vf2


@njit(cache=True, inline="always")
def _scan(U0_lo, U0_hi, step, tol, H0, scales, m, res, Hbuf, pbuf, J2, fw, max_stride, folds):
    """The strided scan of ``_find_fast`` and what follows it; ``folds``: a lost equilibrium is
    located as a fold of the static branch (status -1: such a fold was not this branch's)."""
    status, s, w, V1, V2 = _start(U0_lo, step, H0, scales, m, res, Hbuf, pbuf, J2, 1, fw)
    if status >= 0:
        return status, U0_lo, w, V1, V2
    a, sa, Va1, Va2 = U0_lo, s, V1, V2
    Up, sp, Vp1, Vp2 = np.nan, np.nan, V1, V2     # the previous lattice point evaluated
    force_one = False
    U_lost = np.inf         # the lowest stride's end where the equilibrium was lost (a fold ahead)
    Uf, Vf1, Vf2 = np.inf, 0.0, 0.0     # the fold located (``_static_fold``), inf: none
    tried = False           # a fold was looked for (once per search)
    Dp, Da = np.nan, J2[0, 0] * J2[1, 1] - J2[0, 1] * J2[1, 0]    # det of the static block at Up, a
    while a < U0_hi:
        # no slope yet, or max Re lambda falling: no crossing in sight, but a falling mode often
        # meets a rising one (coupled-mode flutter) soon after, so half the largest stride
        k = 1 if force_one else max(max_stride // 2, 1)
        if not force_one and np.isfinite(sp):
            if sa > sp:
                Ur = a - sa * (a - Up) / (sa - sp)      # extrapolated crossing
                k = max(int(min((Ur - a) / step, max_stride)), 1)
        force_one = False
        if folds and not tried and k > 1 and 0 < Da < Dp:
            # det of the static block falls as the square root of the distance to a fold (further
            # away more slowly): where its extrapolation puts one within two such strides, locate
            # it first (a stride past a fold fails only after Newton's 40 iterations)
            if Da * Da * (a - Up) / (Dp * Dp - Da * Da) < 2 * k * step:
                tried = True
                Uf, Vf1, Vf2 = _fold_above(a, Va1, Va2, H0, scales, m, res, Hbuf, pbuf, J2)
                U_lost = min(U_lost, Uf)
        b = a
        kk = 0          # lattice steps taken: never onto or past a point lost from a stride before
        for _ in range(k):
            nb = _lattice_next(b, step, U0_hi)
            if kk > 0 and nb >= U_lost:
                break
            b = nb
            kk += 1
        # secant predictor of the equilibrium at b
        g1, g2 = Va1, Va2
        if np.isfinite(Up) and a > Up:
            f = (b - a) / (a - Up)
            g1, g2 = Va1 + f * (Va1 - Vp1), Va2 + f * (Va2 - Vp2)
        # a failure on a stride or from a predictor is redone below the reference's way
        redo = kk > 1 or g1 != Va1 or g2 != Va2
        if b >= Uf:     # the first lattice point past the fold located: lost, no Newton there
            sb, wb, Vb1, Vb2, code = np.nan, 0.0, Va1, Va2, 1
        elif b >= U_lost:
            # lost from a stride's predictor before: one lattice step the reference's way at once
            sb, wb, Vb1, Vb2, code = _growth(b, Va1, Va2, H0, scales, m, res, Hbuf, pbuf, J2, 0, fw)
        else:
            sb, wb, Vb1, Vb2, code = _growth(b, g1, g2, H0, scales, m, res, Hbuf, pbuf, J2, 2 if redo else 1, fw)
            if code != 0 and redo:
                if kk > 1:
                    if code == 1 and folds and not tried:     # a fold inside the stride?
                        tried = True
                        Uf, Vf1, Vf2 = _fold_above(a, Va1, Va2, H0, scales, m, res, Hbuf, pbuf, J2)
                    force_one = not Uf <= b
                    U_lost = min(b, Uf)
                    continue
                # redo the reference's way: one lattice step, continued from a's equilibrium
                sb, wb, Vb1, Vb2, code = _growth(b, Va1, Va2, H0, scales, m, res, Hbuf, pbuf, J2, 0, fw)
        if code != 0:
            if code == 1 and folds and not tried:      # the reference's verdict: lost; where is the fold?
                tried = True
                Uf, Vf1, Vf2 = _fold_above(a, Va1, Va2, H0, scales, m, res, Hbuf, pbuf, J2)
            if Uf <= b:
                return _at_fold(a, sa, Va1, Va2, Uf, Vf1, Vf2, tol, H0, scales, m, res, Hbuf, pbuf, J2, fw)
            return _bisect(a, b, Va1, Va2, code, tol, H0, scales, m, res, Hbuf, pbuf, J2, fw)
        if sb > 0:
            return _refine(a, sa, Va1, Va2, b, sb, Vb1, Vb2, J2, step, tol, H0, scales, m, res, Hbuf, pbuf, fw)
        Up, sp, Vp1, Vp2 = a, sa, Va1, Va2
        a, sa, Va1, Va2 = b, sb, Vb1, Vb2
        Dp, Da = Da, J2[0, 0] * J2[1, 1] - J2[0, 1] * J2[1, 0]
        if a >= U_lost:     # the equilibrium was there after all (a bad predictor): stride on
            U_lost = np.inf
    return 0, np.nan, 0.0, Va1, Va2


@njit(cache=True, inline="always")
def _refine(a, sa, Va1, Va2, b, sb, Vb1, Vb2, J2, step, tol, H0, scales, m, res, Hbuf, pbuf, fw):
    """A sign change of max Re lambda between the lattice points a < b (possibly several steps
    apart): the root by regula falsi (Illinois), the reference's lattice interval and its
    bisection replayed."""
    lo, slo, Vl1, Vl2 = a, sa, Va1, Va2
    hi, shi, Vh1, Vh2 = b, sb, Vb1, Vb2
    side = 0
    for _ in range(60):
        if hi - lo <= 0.5 * tol:
            break
        x = hi - shi * (hi - lo) / (shi - slo)
        if not (lo < x < hi):
            x = 0.5 * (lo + hi)
        # a step that lands next to an end would shrink the bracket by no more than itself: go
        # a quarter of the target width beyond the estimate, so the root is bracketed tightly
        d = 0.125 * tol
        if x - lo < d:
            x = min(lo + 2 * d, 0.5 * (lo + hi))
        elif hi - x < d:
            x = max(hi - 2 * d, 0.5 * (lo + hi))
        t = (x - lo) / (hi - lo)
        s, w, V1, V2, code = _growth(x, Vl1 + t * (Vh1 - Vl1), Vl2 + t * (Vh2 - Vl2), H0, scales, m, res, Hbuf,
                                     pbuf, J2, 2, fw)     # failing: Newton from the stable side
        if code != 0:
            s, w, V1, V2, code = _growth(x, Vl1, Vl2, H0, scales, m, res, Hbuf, pbuf, J2, 0, fw)
        if code != 0:       # the equilibrium is lost inside: the reference's bisection, from the lattice
            break
        if s <= 0:
            lo, slo, Vl1, Vl2 = x, s, V1, V2
            if side == -1:
                shi *= 0.5
            side = -1
        else:
            hi, shi, Vh1, Vh2 = x, s, V1, V2
            if side == 1:
                slo *= 0.5
            side = 1
    # the lattice interval [la, lb] of the reference's scan: la <= root < lb
    la = a
    lb = _lattice_next(la, step, b)
    while lb <= lo and lb < b:
        la = lb
        lb = _lattice_next(la, step, b)
    if hi - lo > 0.5 * tol:         # regula falsi stopped early: bisect that interval for real
        return _bisect(la, lb, Vl1, Vl2, 0, tol, H0, scales, m, res, Hbuf, pbuf, J2, fw)
    why = 0
    while lb - la > tol:
        c = 0.5 * (la + lb)
        if c <= lo:
            la = c
        elif c >= hi:
            lb = c
        else:
            s, w, Vc1, Vc2, code = _growth(c, Vl1, Vl2, H0, scales, m, res, Hbuf, pbuf, J2, 1, fw)
            if code == 0 and s <= 0:
                la = lo = c
                Vl1, Vl2 = Vc1, Vc2
            else:
                lb = hi = c
                why = code
    return _conclude(0.5 * (la + lb), why, Vl1, Vl2, 1, H0, scales, m, res, Hbuf, pbuf, J2, fw)
