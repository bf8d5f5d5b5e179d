"""Fold shape a(x), the smooth channel extensions, channel height, gap and separation point.

Coordinates (seed Fig. 1): x runs along the flow; the vibrating body occupies [0, L], the
upstream extension [-L0, 0] and the downstream extension [L, L + L2].  Only one half of the
symmetric channel is modelled; the half-channel height is

    H(x, t) = H0 - a(x) - w(x, t)                                         (seed eq. 1)

with w(x, t) = V2 + V1 (x - L1) on the rigid body, V = [V1, V2] the rotation and lift of eq. (2).
On the extensions a(x) + w(x, t) is a cubic Hermite spline that starts flat at the channel wall
(a = 0, so H = H0 at the inlet and outlet) and joins the moving body with continuous height and
slope.  Everything is linear in V:

    a(x) + w(x, t) = a_rest(x) + phi(x) . V(t),    H = H0 - a_rest - phi . V

so ``phi`` (2 x N) is minus dH/dV and its running integral ``Phi`` gives the flow displaced by the
moving wall (continuity, eq. 5).

Shape reconstruction (labelled *reconstructed*, see docs/reconstruction.md): the printed eq. (11) is
rounded; its two parabolas do not meet at x = 7.1 mm and the second one peaks above H0.
``c1_refit`` keeps the first parabola and refits the second so that the shape is C1 at 7.1 mm and
peaks at H0 - g = 6.87 mm (the seed's H0 = 7.12 mm, g = 0.25 mm).  ``shifted_constant`` keeps the
printed curvature -870 and slope 12.95 and only lowers the constant to -0.041320 (same peak),
leaving a 0.05 mm step at the joint.  ``keep_curvature`` keeps the first parabola and the printed
curvature A2 = -870 (so the Hertz radius 1/1740 m behind the seed's kH = 304 holds) and moves the
joint instead: the second parabola a_peak + A2 (x - x_p)^2 touches the first one (C1) where their
difference has a double root, which gives x_j = 7.1521 mm, B2 = 13.0818, C2 = -0.042306 (see
``_keep_curvature_pieces``; no printed coefficient changes by more than 3 %).  The peak height is fixed by the reference shape; a
different ``gap`` moves the channel wall, H0 = max a + gap.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from .kernel import kernel

from .params import GeometryParams

#: the reference (seed) fold length [m] and joint of the two parabolas [m]
L_REF = 8.64e-3
X_JOINT_REF = 7.1e-3
#: reference peak height of the fold, H0 - g of the seed [m]
A_PEAK_REF = 7.12e-3 - 0.25e-3
#: first parabola of eq. (11) [m, with x in m]
A1_REF, B1_REF, C1_REF = -5.79, 0.72, 0.0019


#: printed curvature of the second parabola of eq. (11) [1/m]
A2_PRINTED = -870.0


@lru_cache(maxsize=None)
def _keep_curvature_pieces() -> tuple[tuple[float, float, float], float]:
    """(A2, B2, C2) and the joint x_j of the ``keep_curvature`` reconstruction [m].

    The second parabola with the printed A2 and its vertex at height A_PEAK_REF is
    a2 = A_PEAK_REF + A2 (x - x_p)^2.  It joins the first parabola a1 with equal height and slope
    where d = a1 - a2, a quadratic in x, has a double root: its discriminant in x vanishes,
    which is a quadratic in x_p.  Of its two roots the one with the joint inside the body is taken.
    """
    A1, B1, C1, A2 = A1_REF, B1_REF, C1_REF, A2_PRINTED
    D = A1 - A2
    # d = D x^2 + (B1 + 2 A2 x_p) x + (C1 - a_peak - A2 x_p^2); (B1 + 2 A2 x_p)^2 = 4 D (C1 - a_peak - A2 x_p^2)
    qa = 4 * A2 * A2 + 4 * D * A2
    qb = 4 * A2 * B1
    qc = B1 * B1 - 4 * D * (C1 - A_PEAK_REF)
    disc = qb * qb - 4 * qa * qc
    for sgn in (1.0, -1.0):
        xp = (-qb + sgn * np.sqrt(disc)) / (2 * qa)
        xj = -(B1 + 2 * A2 * xp) / (2 * D)
        if 0.0 < xj < xp < L_REF:
            return (A2, -2 * A2 * xp, A_PEAK_REF + A2 * xp * xp), float(xj)
    raise ValueError("keep_curvature: no joint inside the body")   # unreachable for the seed's data


def reference_joint(shape: str) -> float:
    """Joint of the two parabolas of the reference shape [m]: 7.1 mm, or moved by ``keep_curvature``."""
    return _keep_curvature_pieces()[1] if shape == "keep_curvature" else X_JOINT_REF


def _reference_pieces(shape: str) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """Coefficients (A, B, C) of the two parabolas of the reference shape, x and a in metres."""
    p1 = (A1_REF, B1_REF, C1_REF)
    xj = X_JOINT_REF
    if shape == "keep_curvature":
        return p1, _keep_curvature_pieces()[0]
    if shape == "c1_refit":
        a_j = A1_REF * xj**2 + B1_REF * xj + C1_REF
        s_j = 2 * A1_REF * xj + B1_REF
        # a2 = a_j + s_j (x - xj) + c (x - xj)^2 with peak a_j - s_j^2/(4c) = A_PEAK_REF
        c = -s_j**2 / (4.0 * (A_PEAK_REF - a_j))
        A2 = c
        B2 = s_j - 2 * c * xj
        C2 = a_j - s_j * xj + c * xj**2
        return p1, (A2, B2, C2)
    if shape == "shifted_constant":
        A2, B2 = A2_PRINTED, 12.95
        C2 = A_PEAK_REF + B2**2 / (4 * A2)   # peak value C - B^2/(4A) = A_PEAK_REF
        return p1, (A2, B2, C2)
    raise ValueError(f"unknown shape {shape!r}")


@dataclass(frozen=True)
class FoldShape:
    """The fold profile a(x) on [0, L]: two parabolas, a = A x^2 + B x + C [m] on each piece.

    ``pieces`` is a (2, 5) array of rows (x_lo, x_hi, A, B, C).
    """
    pieces: np.ndarray
    L: float

    @classmethod
    def from_params(cls, gp: GeometryParams) -> "FoldShape":
        (A1, B1, C1), (A2, B2, C2) = _reference_pieces(gp.shape)
        k = L_REF / gp.L        # x_ref = k x : the shape is stretched to length L
        s = gp.shape_scale      # heights scaled
        xj = reference_joint(gp.shape) / k
        rows = [(0.0, xj, s * A1 * k * k, s * B1 * k, s * C1),
                (xj, gp.L, s * A2 * k * k, s * B2 * k, s * C2)]
        return cls(np.array(rows, dtype=float), gp.L)

    def a(self, x) -> np.ndarray:
        """Height of the fold surface above the channel wall, a(x) [m], for x in [0, L]."""
        x = np.asarray(x, dtype=float)
        lo = self.pieces[0]
        hi = self.pieces[1]
        first = x < hi[0]
        return np.where(first, lo[2] * x**2 + lo[3] * x + lo[4], hi[2] * x**2 + hi[3] * x + hi[4])

    def da(self, x) -> np.ndarray:
        """Slope da/dx [-]."""
        x = np.asarray(x, dtype=float)
        lo = self.pieces[0]
        hi = self.pieces[1]
        return np.where(x < hi[0], 2 * lo[2] * x + lo[3], 2 * hi[2] * x + hi[3])

    def peak_radius(self) -> float:
        """Radius of curvature of the shape at its highest point, 1 / |a''| [m] (computed once, as
        ``peak``: every model assembled on the shape asks)."""
        r = self.__dict__.get("_peak_radius")
        if r is None:
            x_peak = self.peak()[0]
            A = self.pieces[0 if x_peak < self.pieces[1, 0] else 1, 2]
            r = 1.0 / (2.0 * abs(A))
            object.__setattr__(self, "_peak_radius", r)
        return r

    def peak(self) -> tuple[float, float]:
        """(x, a) of the highest point of the shape [m] (computed once per shape: a build and the
        model's contact constants both ask)."""
        cached = self.__dict__.get("_peak")
        if cached is None:
            cached = self._find_peak()
            object.__setattr__(self, "_peak", cached)   # a cache, not a field: eq and repr ignore it
        return cached

    def _find_peak(self) -> tuple[float, float]:
        best = (0.0, -np.inf)
        for x_lo, x_hi, A, B, C in self.pieces.tolist():     # floats: numpy scalars' arithmetic, faster
            cands = [x_lo, x_hi]
            if A < 0:
                cands.append(min(max(-B / (2 * A), x_lo), x_hi))
            for x in cands:
                v = A * x * x + B * x + C
                if v > best[1]:
                    best = (float(x), float(v))
        return best


# --------------------------------------------------------------------------------------------
# Coefficient vector for the compiled kernels.  Index names:
GC_L0, GC_L, GC_L2, GC_L1, GC_XJ = 0, 1, 2, 3, 4
GC_A1, GC_B1, GC_C1, GC_A2, GC_B2, GC_C2 = 5, 6, 7, 8, 9, 10
GC_A0, GC_DA0, GC_AL, GC_DAL, GC_H0 = 11, 12, 13, 14, 15
GC_SIZE = 16


@dataclass(frozen=True)
class ChannelGeometry:
    """The channel of one parameter set: shape, H0 and the flow grid with phi, Phi on it.

    Attributes (SI units): ``x`` grid nodes [m] (N,), ``a_rest`` fold surface at rest [m] (N,),
    ``phi`` (2, N) = d(a + w)/dV = -dH/dV, ``Phi`` (2, N) its integral from the inlet,
    ``coef`` the coefficient vector used by the compiled kernels.
    """
    params: GeometryParams
    shape: FoldShape
    H0: float
    x: np.ndarray
    a_rest: np.ndarray
    phi: np.ndarray
    Phi: np.ndarray
    coef: np.ndarray

    @classmethod
    def build(cls, gp: GeometryParams, n_body: int = 64, throat_refine: int = 8) -> "ChannelGeometry":
        shape = FoldShape.from_params(gp)
        x_peak, a_peak = shape.peak()
        H0 = a_peak + gp.gap
        L, L0, L2, L1 = gp.L, gp.L0, gp.L2, gp.L1
        (_, xj, A1, B1, C1), (_, _, A2, B2, C2) = shape.pieces.tolist()
        # a(0), a'(0) on the first parabola and a(L), a'(L) on the second: FoldShape.a and .da's
        # arithmetic on floats (the same numbers, without four numpy calls)
        coef = np.array([L0, L, L2, L1, xj, A1, B1, C1, A2, B2, C2, A1 * (0.0 * 0.0) + B1 * 0.0 + C1,
                         2 * A1 * 0.0 + B1, A2 * (L * L) + B2 * L + C2, 2 * A2 * L + B2, H0])
        x = make_grid(L0, L, L2, x_peak, n_body, throat_refine)
        a_rest, phi, Phi = grid_values(x, coef)
        return cls(gp, shape, H0, x, a_rest, phi, Phi, coef)

    def height(self, V=(0.0, 0.0)) -> np.ndarray:
        """Channel half-height H(x) on the grid for the displacement V = [V1, V2] [m]."""
        V = np.asarray(V, dtype=float)
        return self.H0 - self.a_rest - V @ self.phi

    def reference_height(self, U0_reference: str = "inlet") -> float:
        """Channel half-height at rest at the point whose velocity U0 is [m].

        ``inlet``: x = -L0, where H = H0.  ``body_start``: x = 0, the body's leading edge, where
        H = H0 - a(0) (seed eq. 7 puts u = U0 there).  The inlet flow rate per unit depth is
        U0 times this height (``Model.flow_factor``).
        """
        if U0_reference == "inlet":
            return float(self.H0)
        if U0_reference == "body_start":
            return float(self.H0 - self.coef[GC_A0])
        raise ValueError(f"unknown U0_reference {U0_reference!r}")

    def dH_dV(self) -> np.ndarray:
        """dH/dV on the grid, (2, N): per unit rotation [m/rad] and per unit lift [-]."""
        return -self.phi

    def gap(self, V=(0.0, 0.0)) -> tuple[float, float]:
        """(g, x_min): minimum half-height of the channel [m] and where it is [m]."""
        g, xm = throat(float(V[0]), float(V[1]), self.coef)
        return g, xm

    def separation_point(self, V, eta: float) -> float:
        """x_FS [m] downstream of the narrowest point where H(x_FS) = eta g (eq. 8)."""
        V = np.asarray(V, dtype=float)
        g, xm = self.gap(V)
        H = self.height(V)
        return separation(V[0], V[1], g, xm, eta, self.x, H, self.coef)

    def glottal_area(self, V, h: float) -> float:
        """Glottal area of both folds, 2 h max(g, 0) [m^2]."""
        return 2.0 * h * max(self.gap(V)[0], 0.0)


@kernel
def make_grid(L0, L, L2, x_peak, n_body, refine):
    """Grid nodes on [-L0, L + L2]: spacing L/n_body, refined by ``refine`` near the throat [m].

    Nodes fall on -L0, 0, L, L + L2 exactly; the refined window is x_peak +- 0.1 L within [0, L].
    The pieces are numpy's ``linspace`` (node i = start + i (stop - start)/(n - 1), the last one
    stop), merged in order, a node closer than 1e-12 L to the one before dropped, in one compiled call: the nodes
    of ``np.unique(np.concatenate(linspaces))`` to the last bit (``tests/test_geometry.py``)."""
    d = L / n_body
    n0 = max(int(np.ceil(L0 / d - 1e-9)), 1) + 1
    n2 = max(int(np.ceil(L2 / d - 1e-9)), 1) + 1
    lo = max(x_peak - 0.1 * L, 0.0)
    hi = min(x_peak + 0.1 * L, L)
    n3 = int(np.ceil((hi - lo) / (d / refine))) + 1 if refine > 1 else 0
    x = np.empty(n0 + n_body + 1 + n2 + n3)
    k = _linspace(x, 0, -L0, 0.0, n0)
    k = _linspace(x, k, 0.0, L, n_body + 1)
    k = _linspace(x, k, L, L + L2, n2)
    _linspace(x, k, lo, hi, n3)
    # insertion sort: the pieces are sorted runs, so it moves only the refined window's nodes;
    # the same array as ``x.sort()``, whose quicksort costs numba about 2 CPU s to compile
    for i in range(1, x.shape[0]):
        v = x[i]
        j = i - 1
        while j >= 0 and x[j] > v:
            x[j + 1] = x[j]
            j -= 1
        x[j + 1] = v
    out = np.empty_like(x)
    out[0] = x[0]
    m = 1
    prev = x[0]     # the previous distinct node (np.unique), kept or not
    for i in range(1, x.shape[0]):
        if x[i] != prev:
            if x[i] - prev > 1e-12 * L:
                out[m] = x[i]
                m += 1
            prev = x[i]
    return out[:m].copy()


@kernel
def _linspace(out, k, start, stop, num):
    """``np.linspace(start, stop, num)`` written into out[k:k + num], its arithmetic exactly; the
    next free index."""
    div = num - 1
    delta = stop - start
    step = delta / div if div > 0 else 0.0
    for i in range(num):
        if div <= 0:
            out[k + i] = i * delta + start
        elif step == 0.0:
            out[k + i] = i / div * delta + start
        else:
            out[k + i] = i * step + start
    if num > 1:
        out[k + num - 1] = stop
    return k + num


# --------------------------------------------------------------------------------------------
# Compiled scalar functions shared by both solvers.

@kernel
def hermite(s):
    """The cubic Hermite basis on s in [0, 1] and its derivatives d/ds: the one definition used by
    the surface (a + w) and the shape functions phi of the extensions.

    Returns (h00, h10, h01, h11, d00, d10, d01, d11): h00, h01 weight the end values at s = 0, 1;
    h10, h11 the end slopes (times the interval length).
    """
    h00 = 2 * s**3 - 3 * s**2 + 1
    h10 = s**3 - 2 * s**2 + s
    h01 = -2 * s**3 + 3 * s**2
    h11 = s**3 - s**2
    d00 = 6 * s**2 - 6 * s
    d10 = 3 * s**2 - 4 * s + 1
    d01 = -6 * s**2 + 6 * s
    d11 = 3 * s**2 - 2 * s
    return h00, h10, h01, h11, d00, d10, d01, d11


@kernel
def surface(x, V1, V2, c):
    """(a + w, d(a + w)/dx) at x for displacement V: the fold surface height above the wall [m]."""
    L0 = c[GC_L0]
    L = c[GC_L]
    L2 = c[GC_L2]
    L1 = c[GC_L1]
    if x < 0.0:
        s = (x + L0) / L0
        if s < 0.0:
            return 0.0, 0.0
        p1 = c[GC_A0] + V2 - V1 * L1
        m1 = (c[GC_DA0] + V1) * L0
        h00, h10, h01, h11, d00, d10, d01, d11 = hermite(s)
        return h01 * p1 + h11 * m1, (d01 * p1 + d11 * m1) / L0
    if x > L:
        s = (x - L) / L2
        if s > 1.0:
            return 0.0, 0.0
        p0 = c[GC_AL] + V2 + V1 * (L - L1)
        m0 = (c[GC_DAL] + V1) * L2
        h00, h10, h01, h11, d00, d10, d01, d11 = hermite(s)
        return h00 * p0 + h10 * m0, (d00 * p0 + d10 * m0) / L2
    if x < c[GC_XJ]:
        A, B, C = c[GC_A1], c[GC_B1], c[GC_C1]
    else:
        A, B, C = c[GC_A2], c[GC_B2], c[GC_C2]
    return A * x * x + B * x + C + V2 + V1 * (x - L1), 2 * A * x + B + V1


@kernel
def basis(x, c):
    """phi(x) = d(a + w)/dV at x: (per unit V1 [m/rad], per unit V2 [-])."""
    L0 = c[GC_L0]
    L = c[GC_L]
    L2 = c[GC_L2]
    L1 = c[GC_L1]
    if x < 0.0:
        s = max((x + L0) / L0, 0.0)
        h00, h10, h01, h11 = hermite(s)[:4]
        return -L1 * h01 + L0 * h11, h01
    if x > L:
        s = min((x - L) / L2, 1.0)
        h00, h10, h01, h11 = hermite(s)[:4]
        return (L - L1) * h00 + L2 * h10, h00
    return x - L1, 1.0


@kernel
def basis_integral(x, c):
    """Phi(x) = integral of phi from the inlet -L0 to x (exact) [m^2/rad, m]."""
    L0 = c[GC_L0]
    L = c[GC_L]
    L2 = c[GC_L2]
    L1 = c[GC_L1]
    s = min(max((x + L0) / L0, 0.0), 1.0)
    I01 = s**3 - s**4 / 2
    I11 = s**4 / 4 - s**3 / 3
    P1 = -L1 * L0 * I01 + L0 * L0 * I11
    P2 = L0 * I01
    if x <= 0.0:
        return P1, P2
    xb = min(x, L)
    P1 += (xb - L1) ** 2 / 2 - L1 * L1 / 2
    P2 += xb
    if x <= L:
        return P1, P2
    s = min((x - L) / L2, 1.0)
    I00 = s - s**3 + s**4 / 2
    I10 = s**4 / 4 - 2 * s**3 / 3 + s**2 / 2
    return P1 + L2 * ((L - L1) * I00 + L2 * I10), P2 + L2 * I00


@kernel
def grid_values(x, c):
    """(a_rest (N,), phi (2, N), Phi (2, N)) on the grid x: ``surface`` at rest, ``basis`` and
    ``basis_integral`` at every node, in one compiled loop (the same numbers as calling them node
    by node)."""
    n = x.shape[0]
    a_rest = np.empty(n)
    phi = np.empty((2, n))
    Phi = np.empty((2, n))
    for i in range(n):
        a_rest[i] = surface(x[i], 0.0, 0.0, c)[0]
        p1, p2 = basis(x[i], c)
        phi[0, i] = p1
        phi[1, i] = p2
        q1, q2 = basis_integral(x[i], c)
        Phi[0, i] = q1
        Phi[1, i] = q2
    return a_rest, phi, Phi


@kernel
def throat(V1, V2, c):
    """(g, x_min): the minimum half-height over the body and its position [m].

    Exact for the piecewise-parabolic body: the maximum of a(x) + V1 (x - L1) on each piece is
    at its vertex (clipped to the piece).  The extensions are monotone and never narrower.
    """
    best = -1e300
    xbest = 0.0
    L1 = c[GC_L1]
    for k in range(2):
        if k == 0:
            lo, hi, A, B, C = 0.0, c[GC_XJ], c[GC_A1], c[GC_B1], c[GC_C1]
        else:
            lo, hi, A, B, C = c[GC_XJ], c[GC_L], c[GC_A2], c[GC_B2], c[GC_C2]
        for j in range(3):
            if j == 0:
                xs = lo
            elif j == 1:
                xs = hi
            else:
                if A >= 0.0:
                    continue
                xs = min(max(-(B + V1) / (2 * A), lo), hi)
            v = A * xs * xs + B * xs + C + V1 * (xs - L1)
            if v > best:
                best = v
                xbest = xs
    return c[GC_H0] - best - V2, xbest


@kernel
def separation(V1, V2, g, x_min, eta, x, H, c):
    """Separation point x_FS > x_min with H(x_FS) = eta g (eq. 8) [m].

    ``H`` is the half-height on the grid ``x``.  The crossing is bracketed on the grid and refined
    by safeguarded Newton steps on the exact surface.  Returns the outlet if H never reaches eta g.
    """
    target = eta * g
    n = x.shape[0]
    k = 0
    while k < n and x[k] <= x_min:
        k += 1
    while k < n and H[k] < target:
        k += 1
    if k >= n:
        return x[n - 1]
    lo = max(x[k - 1], x_min) if k > 0 else x[0]
    hi = x[k]
    H0 = c[GC_H0]
    s_lo = surface(lo, V1, V2, c)[0]
    f_lo = H0 - s_lo - target
    f_hi = H[k] - target
    if f_lo >= 0.0:
        return lo
    xs = lo + (hi - lo) * (-f_lo) / (f_hi - f_lo)
    for _ in range(30):
        s, ds = surface(xs, V1, V2, c)
        f = H0 - s - target
        if f > 0.0:
            hi = xs
        else:
            lo = xs
        if abs(f) < 1e-15 or hi - lo < 1e-15:
            break
        dfdx = -ds
        step_ok = dfdx > 0.0
        if step_ok:
            xn = xs - f / dfdx
            step_ok = lo < xn < hi
        xs = xn if step_ok else 0.5 * (lo + hi)
    return xs
