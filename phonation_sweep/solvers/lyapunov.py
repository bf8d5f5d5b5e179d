"""First Lyapunov coefficient l1 of a Hopf point (the threshold's ``criticality = "lyapunov"``).

Kuznetsov (Elements of Applied Bifurcation Theory, eq. 3.20):
l1 = Re[<p, C(q,q,qb)> - 2 <p, B(q, A^-1 B(q,qb))> + <p, B(qb, (2iw - A)^-1 B(q,q))>] / (2 w)
with the second and third derivatives B, C of the right-hand side by central differences in
coordinates scaled by the gap.  The stencil points of each stage (the state matrix; B(q,qb),
B(q,q) and C(q,q,qb); the two B of the solved vectors) go to the compiled right-hand side in one
call (``Model.rates``, row by row the same numbers as ``Model.rate``), and are summed in the same
order as one call per point would be.
"""
from __future__ import annotations

import numpy as np

from ..physics.model import Model
from .equilibrium import _scales

_SIGNS3 = [(sa, sb, sc) for sa in (1, -1) for sb in (1, -1) for sc in (1, -1)]


def _b_rows(u, v, h):
    """Stencil rows of the complex bilinear form B(u, v): four real forms of four points each."""
    rows = []
    for a, b in ((u.real, v.real), (u.imag, v.imag), (u.real, v.imag), (u.imag, v.real)):
        rows += [h * a + h * b, h * a - h * b, -h * a + h * b, -h * a - h * b]
    return rows


def _b_value(F, h):
    """B(u, v) from the 16 values of ``_b_rows`` (as rows of F)."""
    br = [(F[i] - F[i + 1] - F[i + 2] + F[i + 3]) / (4 * h * h) for i in range(0, 16, 4)]
    return (br[0] - br[1]) + 1j * (br[2] + br[3])


def _c_terms(u, v, wv):
    """The real trilinear terms of C(u, v, w) that do not vanish: (a, b, c, complex factor)."""
    out = []
    for a, ca in ((u.real, 1), (u.imag, 1j)):
        for b, cb in ((v.real, 1), (v.imag, 1j)):
            for c, cc in ((wv.real, 1), (wv.imag, 1j)):
                if np.any(a) and np.any(b) and np.any(c):
                    out.append((a, b, c, ca * cb * cc))
    return out


def first_lyapunov_coefficient(model: Model, U0: float, V_eq: np.ndarray, h: float = 0.5, x0=None) -> float:
    """First Lyapunov coefficient l1 of the Hopf point at U0 [1/s, in scaled coordinates].

    Central differences in coordinates scaled by the gap (step ``h`` = fraction of a scale, the
    scale being 1 % of ``_scales``); only its sign is used.  ``x0``: the full equilibrium state
    (airway inlets; ``U0`` is then their drive).
    """
    if x0 is None:
        S = _scales(model) * 0.01
        x0 = np.r_[V_eq, 0.0, 0.0]
    else:
        from .airways import state_scales
        S = state_scales(model, U0) * 0.01

    def F(rows):
        Z = np.array(rows)
        return model.rates(x0 + S * Z, U0, phase=1) / S

    n = len(x0)
    rows = []
    for j in range(n):
        e = np.zeros(n)
        e[j] = h
        rows += [e, -e]
    FA = F(rows)
    A = np.zeros((n, n))
    for j in range(n):
        A[:, j] = (FA[2 * j] - FA[2 * j + 1]) / (2 * h)
    lam, vec = np.linalg.eig(A)
    k = int(np.argmin(np.abs(lam.real) + 1e6 * (lam.imag <= 0)))
    w = lam[k].imag
    q = vec[:, k]
    lamT, vecT = np.linalg.eig(A.T)
    kT = int(np.argmin(np.abs(lamT - np.conj(lam[k]))))
    p = vecT[:, kT]
    p = p / np.conj(np.vdot(p, q))      # <p, q> = conj(p) . q = 1
    # normalise q to order-one size in scaled coordinates
    s = 1.0 / np.max(np.abs(q))
    q = q * s
    p = p / np.conj(s)
    qb = np.conj(q)
    # stage 2: B(q, qb), B(q, q) and C(q, q, qb) in one call
    terms = _c_terms(q, q, qb)
    rows = _b_rows(q, qb, h) + _b_rows(q, q, h)
    for a, b, c, _ in terms:
        rows += [h * (sa * a + sb * b + sc * c) for sa, sb, sc in _SIGNS3]
    F2 = F(rows)
    Bqqb, Bqq = _b_value(F2[:16], h), _b_value(F2[16:32], h)
    Cqqqb = np.zeros(n, dtype=complex)
    for t, (a, b, c, fac) in enumerate(terms):
        tot = np.zeros(n)
        for i, (sa, sb, sc) in enumerate(_SIGNS3):
            tot += sa * sb * sc * F2[32 + 8 * t + i]
        Cqqqb += fac * (tot / (8 * h**3))
    # stage 3: the two B of the solved vectors
    x1 = np.linalg.solve(A, Bqqb)
    x2 = np.linalg.solve(2j * w * np.eye(n) - A, Bqq)
    F3 = F(_b_rows(q, x1, h) + _b_rows(qb, x2, h))
    t1 = np.vdot(p, Cqqqb)
    t2 = np.vdot(p, _b_value(F3[:16], h))
    t3 = np.vdot(p, _b_value(F3[16:], h))
    return float(np.real(t1 - 2 * t2 + t3) / (2 * w))
