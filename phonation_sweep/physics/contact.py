"""Impact force (seed eq. 10) and contact stress: Hertz point (sphere) or line (cylinder) contact.

The penetration of the fold through the contact plane (the channel's symmetry plane) is
delta = max over [0, L] of (a(x) + w(x, t) - H0) = max(0, -g): the negative part of the gap.  By
symmetry the plane acts on each fold as a rigid frictionless wall, so the Hertz solutions of a
body of radius r (the fold's radius of curvature at the contact point) pressed on a rigid flat
apply with E* = E / (1 - mu^2) (Johnson 1985, Contact Mechanics, sections 4.2-4.3).  The force
acts at the centre of the contact area, the vertex of the parabola (the point of minimum gap),
and is split between the two spring positions: as generalized forces in V = [V1, V2] it is
-F_H [x_c - L1, 1].

``contact_law``:

* ``hertz_sphere`` (the seed's eq. 10): F_H = kH delta^(3/2), kH = (4/3) E* sqrt(r); contact
  radius a = sqrt(r delta); peak stress p0 = (2 E*/pi) sqrt(delta/r) (Johnson 1985, eqs. 4.22-4.23).
* ``hertz_cylinder``: line contact over the fold's depth h.  Johnson (1985, section 4.2(b),
  eqs. 4.43-4.45) gives, for a load P per unit length, the half-width b = sqrt(4 P r / (pi E*)) and
  the peak pressure p0 = 2 P / (pi b) = sqrt(P E* / (pi r)).  The approach of a line contact has
  no closed form independent of the bodies' far field (it carries a ln(r/b) term).  It is closed
  here by taking the approach delta = b^2 / r, the relation between approach and contact radius of
  the point contact (delta = a^2 / r); then P = (pi/4) E* delta and

      F_H = (pi/4) E* h delta,   b = sqrt(r delta),   p0 = (E*/2) sqrt(delta / r).

  This closure is a **heuristic** carried over from point contact, not a result of line-contact
  theory.  The classical Hertz line-contact approach of a cylinder on a flat,
  delta = (P / (pi E*)) (2 ln(4 r / b) - 1) (the form usually attributed to Johnson 1985, ch. 5,
  and Puttock & Thwaite 1969, not checked against their texts; the constant inside the logarithm
  depends on where the far field is taken), gives a different, nonlinear
  P(delta); docs/reconstruction.md prints the ratio of the two forces over delta/r = 0.01-0.4
  (computed by scripts/reconstruction_table.py).

* ``collision_spring`` (an option, not the seed's): a linear collision spring in the manner of
  Ishizaka & Flanagan (1972, Bell Syst. Tech. J. 51, 1233), who stiffen each mass's spring k by
  h = 3 k while the folds touch.  Here the spring acts on the lift: F = k_col delta with
  k_col = ``collision_factor`` (k1 + k2), the lift stiffness of the structure (3 is their value);
  the stress is the peak of the elliptical (Hertz line-contact) pressure carrying F over the contact
  width 2 b = 2 sqrt(r delta) and the depth h, p0 = 2 F / (pi h b) (Johnson 1985, eq. 4.45 with
  P = F / h).  docs/measures.md ("Contact") tabulates what each law gives at 2.8 m/s
  (scripts/contact_table.py).

The two Hertz laws use the same E* (so the same material): the one implied by the given kH,
E* = 3 kH / (4 sqrt(r_peak)), or E / (1 - mu^2) with ``kH_from_material``.  Both have the contact
width 2 sqrt(r delta); Hertz theory assumes it small against r, i.e. delta / r << 1.
"""
from __future__ import annotations

import math

from .kernel import kernel

#: contact laws and their code in the kernels' contact vector
CONTACT_LAW_CODES = {"hertz_sphere": 0, "hertz_cylinder": 1, "collision_spring": 2}

# the laws below are inlined at numba's IR level into ``force_and_stress`` (one compilation
# instead of six for the model's right-hand side; called from Python each compiles on its own)

@kernel(inline="always")
def hertz_force(delta, kH):
    """Impact force F_H = kH delta^1.5 [N] for a penetration delta [m] (0 if delta <= 0)."""
    if delta <= 0.0:
        return 0.0
    return kH * delta * math.sqrt(delta)


@kernel(inline="always")
def contact_stress(delta, E_star, radius):
    """Peak Hertz contact stress of the point contact (2 E*/pi) sqrt(delta/r) [Pa] (0 if delta <= 0)."""
    if delta <= 0.0 or radius <= 0.0:
        return 0.0
    return 2.0 * E_star / math.pi * math.sqrt(delta / radius)


@kernel(inline="always")
def line_force(delta, E_star, depth):
    """Line-contact force (pi/4) E* h delta [N] over the depth h [m] (0 if delta <= 0)."""
    if delta <= 0.0:
        return 0.0
    return 0.25 * math.pi * E_star * depth * delta


@kernel(inline="always")
def line_stress(delta, E_star, radius):
    """Peak pressure of the line contact sqrt(P E*/(pi r)) = (E*/2) sqrt(delta/r) [Pa]."""
    if delta <= 0.0 or radius <= 0.0:
        return 0.0
    return 0.5 * E_star * math.sqrt(delta / radius)


@kernel(inline="always")
def spring_force_and_stress(delta, k_col, depth, radius):
    """Collision spring: F = k_col delta [N] and the peak 2 F / (pi h sqrt(r delta)) [Pa] of the
    elliptical pressure over the contact width (0, 0 if delta <= 0)."""
    if delta <= 0.0:
        return 0.0, 0.0
    F = k_col * delta
    b = math.sqrt(radius * delta) if radius > 0.0 else 0.0
    return F, (2.0 * F / (math.pi * depth * b) if b > 0.0 and depth > 0.0 else 0.0)


@kernel
def force_and_stress(delta, law, kH, E_star, depth, radius):
    """(F_H [N], peak stress [Pa]) of the contact law with code ``law`` (CONTACT_LAW_CODES); for
    the collision spring ``kH`` carries its stiffness k_col [N/m]."""
    if law == 1:
        return line_force(delta, E_star, depth), line_stress(delta, E_star, radius)
    if law == 2:
        return spring_force_and_stress(delta, kH, depth, radius)
    return hertz_force(delta, kH), contact_stress(delta, E_star, radius)


def contact_width(delta: float, radius: float) -> float:
    """Width of the contact zone 2 sqrt(r delta) [m] (diameter, or 2 b for the line contact)."""
    return 2.0 * math.sqrt(radius * delta) if delta > 0 and radius > 0 else 0.0


def hertz_constant(E: float, poisson: float, radius: float) -> float:
    """kH = (4/3) E/(1 - mu^2) sqrt(r) [N m^-3/2]; r = 1/(2*870) m gives the seed's 304."""
    return 4.0 / 3.0 * E / (1.0 - poisson**2) * math.sqrt(radius)


def contact_constants(cp, r_peak: float, k_lift: float = math.nan) -> tuple[float, float]:
    """(kH [N m^-3/2], E* [Pa]) of the one contact material used for force and stress.

    ``cp`` is a ContactParams; ``r_peak`` the radius of curvature of the fold at its peak [m].
    kH is the given one, or (4/3) E/(1 - mu^2) sqrt(r) with ``kH_from_material``; E* = 3 kH/(4 sqrt r).
    For ``contact_law = "collision_spring"`` the first number is the spring's stiffness
    k_col = collision_factor k_lift [N/m] instead, ``k_lift`` the lift stiffness k1 + k2 [N/m].
    """
    kH = hertz_constant(cp.E, cp.poisson, r_peak) if cp.kH_from_material else cp.kH
    E_star = 3.0 * kH / (4.0 * math.sqrt(r_peak))
    if getattr(cp, "contact_law", "") == "collision_spring":
        return cp.collision_factor * k_lift, E_star
    return kH, E_star
