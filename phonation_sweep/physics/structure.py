"""Mass properties, three-mass equivalent, spring tuning, Rayleigh damping and in-vacuo modes.

Generalized coordinates (seed eq. 2): V = [V1, V2] = [(w2 - w1) / (2 l), (w1 + w2) / 2], rotation
[rad] and lift [m] of the rigid body, w(x) = V2 + V1 (x - L1).  With the tissue filling the region
0 <= y <= a(x) above the wall over the depth h, the kinetic energy is

    T = 1/2 rho_t h  integral_0^L a(x) (V2' + V1' (x - L1))^2 dx = 1/2 V'^T M V'
    M = [[I, S], [S, m]]

with m the mass, S the static moment and I the moment of inertia about L1.  This counts only the
vertical motion w(x).  A rigid rotation by V1 about the wall point (L1, 0) also moves the tissue
at height y along x by -y V1, adding rho_t h int_0^L a(x)^3 / 3 dx to I (``rotary_inertia``; about
1.65 times I itself for the seed's shape).  Two springs k1, k2
at the mass positions L1 - l and L1 + l (Horacek & Svec 2002) give

    K = [[l^2 (k1 + k2), l (k2 - k1)], [l (k2 - k1), k1 + k2]]

and k1, k2 are tuned so that the in-vacuo natural frequencies are f1, f2.  Damping is
proportional, B = eps1 M + eps2 K, with eps1 + eps2 w_i^2 = 2 pi df_i (3 dB bandwidths).
"""
from __future__ import annotations

from dataclasses import dataclass

import math

import numpy as np

from .geometry import FoldShape
from .kernel import kernel
from .params import GeometryParams, ParameterError, StructureParams


@dataclass(frozen=True)
class MassProperties:
    """Mass m [kg], static moment S about L1 [kg m] and moment of inertia I about L1 [kg m^2]."""
    m: float
    S: float
    I: float

    def matrix(self) -> np.ndarray:
        """Mass matrix M in V = [V1, V2]."""
        return np.array([[self.I, self.S], [self.S, self.m]])

    def det(self) -> float:
        """det M [kg^2 m^2] (numpy's, computed once: every spring tuning on these masses asks)."""
        d = self.__dict__.get("_det")
        if d is None:
            d = np.linalg.det(self.matrix())
            object.__setattr__(self, "_det", d)     # a cache, not a field: eq and repr ignore it
        return d

    def three_masses(self, l: float) -> tuple[float, float, float]:
        """Equivalent point masses (m1 at L1 - l, m2 at L1 + l, m3 at L1) [kg]."""
        r = self.I / l**2
        return 0.5 * (r - self.S / l), 0.5 * (r + self.S / l), self.m - r


#: 8-point Gauss-Legendre nodes and weights on [-1, 1] (computed once: leggauss solves an
#: eigenvalue problem, most of a structure build's time when called for every build)
GAUSS_8 = np.polynomial.legendre.leggauss(8)


def mass_properties(shape: FoldShape, gp: GeometryParams, rho_tissue: float,
                    rotary_inertia: bool = False) -> MassProperties:
    """Integrate a(x) exactly (Gauss-Legendre on each parabola) for m, S and I.

    With ``rotary_inertia`` I includes the in-plane term int a^3/3 dx (exact: degree 6 <= 15).
    The integrals are ``shape_moments`` (one compiled call)."""
    m, S, I = shape_moments(shape.pieces, gp.L1, GAUSS_8[0], GAUSS_8[1], rotary_inertia)
    f = rho_tissue * gp.h
    return MassProperties(f * m, f * S, f * I)


@kernel
def pairwise_sum8(v):
    """The sum of 8 numbers in the order of numpy's pairwise summation (``np.sum`` of 8 float64:
    eight partial sums added as a tree), so compiled and numpy sums agree to the last bit."""
    return ((v[0] + v[1]) + (v[2] + v[3])) + ((v[4] + v[5]) + (v[6] + v[7]))


@kernel
def shape_moments(pieces, L1, xg, wg, rotary):
    """(int a dx, int a (x - L1) dx, int a (x - L1)^2 dx (+ int a^3/3 dx if ``rotary``)) over the
    pieces (rows x_lo, x_hi, A, B, C) by the 8-point Gauss-Legendre rule (nodes xg, weights wg on
    [-1, 1]) [m^2, m^3, m^4]: the numbers of the numpy expressions FoldShape.a and np.sum of
    8 terms give, operation for operation (``tests/test_structure.py`` compares them)."""
    m = 0.0
    S = 0.0
    I = 0.0
    ta = np.empty(8)
    ts = np.empty(8)
    ti = np.empty(8)
    tr = np.empty(8)
    x_split = pieces[1, 0]
    for k in range(pieces.shape[0]):
        x_lo, x_hi = pieces[k, 0], pieces[k, 1]
        half, mid = 0.5 * (x_hi - x_lo), 0.5 * (x_hi + x_lo)
        for i in range(8):
            x = half * xg[i] + mid
            w = half * wg[i]
            p = 0 if x < x_split else 1
            a = pieces[p, 2] * (x * x) + pieces[p, 3] * x + pieces[p, 4]
            r = x - L1
            ta[i] = w * a
            ts[i] = ta[i] * r
            ti[i] = ts[i] * r
            tr[i] = w * math.pow(a, 3.0)
        m += pairwise_sum8(ta)
        S += pairwise_sum8(ts)
        I += pairwise_sum8(ti)
        if rotary:
            I += pairwise_sum8(tr) / 3.0
    return m, S, I


def spring_matrix(k1: float, k2: float, l: float) -> np.ndarray:
    """Stiffness matrix in V for springs k1 (at L1 - l) and k2 (at L1 + l) [N/m]."""
    return np.array([[l * l * (k1 + k2), l * (k2 - k1)], [l * (k2 - k1), k1 + k2]])


def tune_springs(mp: MassProperties, l: float, f1: float, f2: float) -> tuple[float, float]:
    """Spring constants (k1, k2) [N/m] giving the in-vacuo natural frequencies f1 < f2 [Hz].

    det(K - w^2 M) = 0 must have the roots w1^2, w2^2: with alpha = l^2 m + 2 S l + I and
    beta = l^2 m - 2 S l + I this is alpha k1 + beta k2 = (w1^2 + w2^2) det M and
    4 l^2 k1 k2 = w1^2 w2^2 det M, a quadratic in k1.  Of its two roots the one with the stiffer
    upstream spring (k1 >= k2) is taken (reconstructed choice; the other mirrors the mode shapes).
    """
    detM = mp.det()
    lam1, lam2 = (2 * np.pi * f1) ** 2, (2 * np.pi * f2) ** 2
    alpha = l * l * mp.m + 2 * mp.S * l + mp.I
    beta = l * l * mp.m - 2 * mp.S * l + mp.I
    s = (lam1 + lam2) * detM
    p = lam1 * lam2 * detM / (4 * l * l)
    disc = s * s - 4 * alpha * beta * p
    if disc < 0 or alpha <= 0 or beta <= 0:
        raise ParameterError(
            f"f1 = {f1!r} Hz, f2 = {f2!r} Hz cannot be reached with two springs at L1 -+ l for this mass "
            f"distribution: f2/f1 must be at least {min_frequency_ratio(mp, l):.4g}")
    roots = [(s + sgn * np.sqrt(disc)) / (2 * alpha) for sgn in (1.0, -1.0)]
    pairs = [(k1, (s - alpha * k1) / beta) for k1 in roots]
    pairs = [pr for pr in pairs if pr[0] > 0 and pr[1] > 0]
    if not pairs:
        raise ParameterError(f"f1 = {f1!r} Hz, f2 = {f2!r} Hz give no positive spring constants")
    pairs.sort(key=lambda pr: pr[1] - pr[0])   # k1 - k2 largest first
    return pairs[0]


def min_frequency_ratio(mp: MassProperties, l: float) -> float:
    """Smallest f2/f1 that two springs at L1 -+ l can produce for these masses."""
    detM = mp.det()
    alpha = l * l * mp.m + 2 * mp.S * l + mp.I
    beta = l * l * mp.m - 2 * mp.S * l + mp.I
    # real roots need, with r = lam2/lam1 >= 1: (1 + r)^2 / r >= alpha beta / (l^2 detM) = q
    q = alpha * beta / (l * l * detM)
    # solve r^2 + (2 - q) r + 1 = 0 for the larger root
    b = 2 - q
    disc = b * b - 4
    if disc < 0:
        return 1.0
    r = (-b + np.sqrt(disc)) / 2
    return float(np.sqrt(r))


def rayleigh_coefficients(f1: float, f2: float, df1: float, df2: float) -> tuple[float, float]:
    """(eps1 [1/s], eps2 [s]) with eps1 + eps2 w_i^2 = 2 pi df_i."""
    w1, w2 = 2 * np.pi * f1, 2 * np.pi * f2
    eps2 = 2 * np.pi * (df2 - df1) / (w2**2 - w1**2)
    eps1 = 2 * np.pi * df1 - eps2 * w1**2
    return float(eps1), float(eps2)


@dataclass(frozen=True)
class Structure:
    """Structural matrices of the 2-DOF body in V = [V1, V2] (SI units)."""
    mass: MassProperties
    k1: float
    k2: float
    eps1: float
    eps2: float
    M: np.ndarray
    K: np.ndarray
    B: np.ndarray
    l: float

    @classmethod
    def build(cls, shape: FoldShape, gp: GeometryParams, sp: StructureParams) -> "Structure":
        return cls.from_mass(mass_properties(shape, gp, sp.rho_tissue, sp.rotary_inertia), gp, sp)

    @classmethod
    def from_mass(cls, mp: MassProperties, gp: GeometryParams, sp: StructureParams) -> "Structure":
        """The structure of the mass properties ``mp`` (of gp's shape, sp.rho_tissue and
        sp.rotary_inertia) with the springs and damping of gp.l, f1, f2, df1, df2."""
        k1, k2 = tune_springs(mp, gp.l, sp.f1, sp.f2)
        eps1, eps2 = rayleigh_coefficients(sp.f1, sp.f2, sp.df1, sp.df2)
        if eps1 < 0 or eps2 < 0:
            raise ParameterError(
                f"df1 = {sp.df1!r} Hz, df2 = {sp.df2!r} Hz give negative Rayleigh damping "
                f"(eps1 = {eps1:.4g} 1/s, eps2 = {eps2:.4g} s): need df1/f1^2 >= df2/f2^2 and df2 >= df1")
        M = mp.matrix()
        K = spring_matrix(k1, k2, gp.l)
        return cls(mp, k1, k2, eps1, eps2, M, K, eps1 * M + eps2 * K, gp.l)


def in_vacuo_modes(M: np.ndarray, B: np.ndarray, K: np.ndarray) -> dict[str, np.ndarray]:
    """Natural frequencies [Hz], 3 dB bandwidths [Hz] and mode shapes of M V'' + B V' + K V = 0.

    From the eigenvalues lambda of the first-order system: f_n = |lambda| / 2 pi and
    df = -2 Re(lambda) / 2 pi (exact for proportional damping).  Mode shapes are the undamped
    eigenvectors in V, normalised to unit lift where possible.
    """
    n = M.shape[0]
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    Minv = np.linalg.inv(M)
    A[n:, :n] = -Minv @ K
    A[n:, n:] = -Minv @ B
    lam = np.linalg.eigvals(A)
    lam = lam[lam.imag > 0]
    lam = lam[np.argsort(np.abs(lam))]
    w2, vec = np.linalg.eig(Minv @ K)
    order = np.argsort(w2.real)
    vec = vec[:, order].real
    return {"natural_frequencies": np.abs(lam) / (2 * np.pi),
            "bandwidths": -2 * lam.real / (2 * np.pi),
            "mode_shapes": vec / np.where(np.abs(vec[1]) > 0, vec[1], 1.0)}
