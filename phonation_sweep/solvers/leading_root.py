"""The eigenvalue with the largest real part of a 2-DOF state matrix, from its characteristic quartic.

The state matrix of the fold model about an equilibrium is J = [[0, I], [A, B]] (2 x 2 blocks:
A = d(V'')/dV, B = d(V'')/dV'), so its eigenvalues are the roots of
det(lambda^2 I - lambda B - A) = lambda^4 + c3 lambda^3 + c2 lambda^2 + c1 lambda + c0 with

    c3 = -(b11 + b22),  c2 = b11 b22 - b12 b21 - a11 - a22,
    c1 = b11 a22 + b22 a11 - b12 a21 - b21 a12,  c0 = a11 a22 - a12 a21.

``leading_root`` solves that quartic by Ferrari's method (the depressed quartic split into two
quadratics by the largest root of its resolvent cubic, Cardano's or the trigonometric formula),
scaled to unit size (lambda / c0^(1/4) and the like), and polishes each root by two Newton steps on
the quartic.  It is used where the upper rows of J are exactly [0, I] (the analytic state matrix);
a general 4 x 4 LAPACK ``eigvals`` (numba's complex ``zgeev``, its copies and workspace queries)
costs tens of microseconds per call, this a fraction of one.  The roots are checked against the
quartic's coefficients (Vieta's sums of the roots and of their products in pairs, to 1e-9 of the
scale): where they fail, e.g. next to a multiple root where two polished roots may meet, it
returns ok False and the caller falls back on ``eigvals``.  ``tests/test_leading_root.py``
compares it with ``eigvals``.
"""
from __future__ import annotations

import numpy as np

from ..physics.kernel import kernel


@kernel(inline="always")
def _cubic_largest(a, b, c):
    """The largest real root of m^3 + a m^2 + b m + c (Cardano, or the trigonometric form where
    all three roots are real), polished by two Newton steps."""
    P = b - a * a / 3.0
    Q = 2.0 * a * a * a / 27.0 - a * b / 3.0 + c
    disc = 0.25 * Q * Q + P * P * P / 27.0
    if disc > 0.0:
        sq = np.sqrt(disc)
        w = -0.5 * Q - sq if Q > 0.0 else -0.5 * Q + sq
        u = np.cbrt(w)
        t = u - P / (3.0 * u) if u != 0.0 else 0.0
    elif P < 0.0:
        r = np.sqrt(-P / 3.0)
        arg = min(max(-0.5 * Q / (r * r * r), -1.0), 1.0)
        t = 2.0 * r * np.cos(np.arccos(arg) / 3.0)
    else:
        t = 0.0
    m = t - a / 3.0
    for _ in range(2):
        f = ((m + a) * m + b) * m + c
        df = (3.0 * m + 2.0 * a) * m + b
        if df == 0.0:
            break
        m -= f / df
    return m


@kernel(inline="always")
def _quadratic(p, q):
    """The two roots of z^2 + p z + q (complex p, q)."""
    d = np.sqrt(p * p - 4.0 * q + 0j)
    # the root of larger magnitude first, the other from the product (no cancellation)
    z1 = -0.5 * (p + d) if (p.real * d.real + p.imag * d.imag) >= 0.0 else -0.5 * (p - d)
    if z1 != 0.0:
        # q / z1 in real arithmetic: numba's and NumPy's complex division round differently, and
        # both tiers (physics/kernel.py) must compute the same bits
        den = z1.real * z1.real + z1.imag * z1.imag
        z2 = complex((q.real * z1.real + q.imag * z1.imag) / den, (q.imag * z1.real - q.real * z1.imag) / den)
    else:
        z2 = -p - z1
    return z1, z2


@kernel(by_address=True)
def leading_root(J):
    """(Re, |Im|, ok) of the root of largest real part of J's characteristic quartic, J =
    [[0, I], [A, B]] (the caller checks the upper rows); ok False where the roots fail the check
    against the quartic's coefficients (the module docstring)."""
    a11, a12, a21, a22 = J[2, 0], J[2, 1], J[3, 0], J[3, 1]
    b11, b12, b21, b22 = J[2, 2], J[2, 3], J[3, 2], J[3, 3]
    c3 = -(b11 + b22)
    c2 = b11 * b22 - b12 * b21 - a11 - a22
    c1 = b11 * a22 + b22 * a11 - b12 * a21 - b21 * a12
    c0 = a11 * a22 - a12 * a21
    sig = max(abs(c3), np.sqrt(abs(c2)), np.cbrt(abs(c1)), np.sqrt(np.sqrt(abs(c0))))
    if not (sig > 0.0 and np.isfinite(sig)):
        return 0.0, 0.0, False
    d3, d2, d1, d0 = c3 / sig, c2 / (sig * sig), c1 / (sig * sig * sig), c0 / (sig * sig * sig * sig)
    # depressed quartic y^4 + p y^2 + q y + r, mu = y - d3 / 4
    sh = 0.25 * d3
    p = d2 - 6.0 * sh * sh
    q = d1 - 2.0 * d2 * sh + 8.0 * sh * sh * sh
    r = d0 - d1 * sh + d2 * sh * sh - 3.0 * sh * sh * sh * sh
    m = max(_cubic_largest(p, 0.25 * p * p - r, -0.125 * q * q), 0.0)
    roots = np.empty(4, dtype=np.complex128)
    if m < 1e-13:       # biquadratic: y^2 = z with z^2 + p z + r = 0
        z1, z2 = _quadratic(p + 0j, r + 0j)
        roots[0] = np.sqrt(z1)
        roots[1] = -roots[0]
        roots[2] = np.sqrt(z2)
        roots[3] = -roots[2]
    else:
        s = np.sqrt(2.0 * m)
        e = 0.5 * q / s
        roots[0], roots[1] = _quadratic(-s + 0j, 0.5 * p + m + e + 0j)
        roots[2], roots[3] = _quadratic(s + 0j, 0.5 * p + m - e + 0j)
    for i in range(4):
        x = roots[i] - sh
        for _ in range(2):
            f = (((x + d3) * x + d2) * x + d1) * x + d0
            df = ((4.0 * x + 3.0 * d3) * x + 2.0 * d2) * x + d1
            if df == 0.0:
                break
            x -= f / df
        roots[i] = x
    # Vieta: the sum of the roots -d3 and of their products in pairs d2 (unit scale)
    s1 = roots[0] + roots[1] + roots[2] + roots[3]
    s2 = (roots[0] * (roots[1] + roots[2] + roots[3]) + roots[1] * (roots[2] + roots[3])
          + roots[2] * roots[3])
    if abs(s1 + d3) > 1e-9 or abs(s2 - d2) > 1e-9:
        return 0.0, 0.0, False
    k = 0
    for i in range(1, 4):
        if roots[i].real > roots[k].real:
            k = i
    return roots[k].real * sig, abs(roots[k].imag) * sig, True
