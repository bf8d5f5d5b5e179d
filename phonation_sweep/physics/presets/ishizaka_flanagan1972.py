"""Preset ``ishizaka_flanagan1972``: the standard values of Ishizaka & Flanagan (1972) in the
two-mass equations of Steinecke & Herzel (1995) (family ``two_mass``).

IF72's own model has nonlinear springs, a vena-contracta entrance loss and viscous terms, and
raises the damping ratios on contact (1.1 / 1.9); the family keeps their parameter values in the
simplified force law that Lucero & Koenig (2005, JASA 118:2798) linearise, so that the linear
threshold can be checked against theirs: Gamma_th = 47.80 N/m, i.e. P_s,th / x0 = 6.83e5 N/m^3.
"""
from __future__ import annotations

import math

from ..families.two_mass import TwoMassParams

DESCRIPTION = ("Ishizaka & Flanagan 1972 standard values in the Steinecke-Herzel two-mass equations "
               "(family two_mass; the set Lucero & Koenig 2005 linearise)")
FAMILY = "two_mass"

_M1, _M2, _K1, _K2 = 0.125e-3, 0.025e-3, 80.0, 8.0
_ZETA1, _ZETA2 = 0.1, 0.6

PARAMS = TwoMassParams(m1=_M1, m2=_M2, k1=_K1, k2=_K2, kc=25.0,
                       r1=2 * _ZETA1 * math.sqrt(_M1 * _K1), r2=2 * _ZETA2 * math.sqrt(_M2 * _K2),
                       collision_factor=3.0, d1=0.25e-2, d2=0.05e-2, l=1.4e-2, a01=0.05e-4, a02=0.05e-4,
                       Q=1.0, Ps=8 * 98.0665, name="ishizaka_flanagan1972")
#: overrides of an asymmetric (Q = 0.8), convergent (a01 = 6e-6 m^2 > a02 = 5e-6 m^2: a smooth static
#: branch) variant, the second parameter set of the family's sensitivity checks (tests, the
#: ``family_elasticities`` table of docs/sensitivity.md, benchmarks/bench_family_sensitivity.py)
ASYMMETRIC_CONVERGENT = {"Q": 0.8, "a01": 6e-6}

_IF = "Ishizaka & Flanagan 1972 (Bell Syst. Tech. J. 51:1233), standard set"
ORIGINS = {
    "m1": f"{_IF}: m1 = 0.125 g", "m2": f"{_IF}: m2 = 0.025 g",
    "k1": f"{_IF}: k1 = 80 kdyn/cm = 80 N/m", "k2": f"{_IF}: k2 = 8 N/m", "kc": f"{_IF}: kc = 25 N/m",
    "r1": f"{_IF}: damping ratio zeta1 = 0.1 open glottis, r1 = 2 zeta1 sqrt(m1 k1) = 0.0200 kg/s",
    "r2": f"{_IF}: damping ratio zeta2 = 0.6 open glottis, r2 = 2 zeta2 sqrt(m2 k2) = 0.0170 kg/s "
          "(IF72's closed-glottis ratios 1.1 / 1.9 are not modelled)",
    "collision_factor": f"{_IF}: contact stiffness 3 k_i",
    "d1": f"{_IF}: d1 = 0.25 cm", "d2": f"{_IF}: d2 = 0.05 cm", "l": f"{_IF}: lg = 1.4 cm",
    "a01": f"{_IF}: Ag01 = 0.05 cm^2", "a02": f"{_IF}: Ag02 = 0.05 cm^2",
    "Q": "symmetric folds (Q = 1)",
    "Ps": f"{_IF}: Ps = 8 cm H2O = 784.5 Pa",
    "rho": "physics: air density 1.2 kg/m^3 (only for the volume flow)",
    "dt": "numerics: RK4 step 20 us (omega dt < 0.04 for the stiffest contact mode)",
    "event_tol": "numerics: events located to 1 ns",
}
