"""Parameter dataclasses of the vocal-fold model, with validation at the boundary.

Every value is in SI units.  The parameters are grouped by concept (geometry,
structure, fluid, contact, numerics); :class:`ModelParams` holds one of each and
offers flat access by name (``eta``, ``gap``, ``f1`` ...), which is what the command
line's ``--set NAME=VALUE`` and the study files use.

Validation raises :class:`ParameterError`, whose message names the parameter, its
value and the allowed range, e.g. ``gap = -0.001 m is out of range: must be > 0``.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields, replace
from functools import lru_cache
from typing import Any, Mapping


class ParameterError(ValueError):
    """A parameter value outside its allowed range (or an unknown parameter name)."""


#: shape reconstructions of the printed eq. (11) (see ``geometry.py`` and docs/reconstruction.md)
SHAPE_RECONSTRUCTIONS = ("c1_refit", "shifted_constant", "keep_curvature")
#: viscous term of the momentum equation (see ``flow.py``)
VISCOUS_MODELS = ("poiseuille", "laplacian", "both", "none")
#: the point whose (rest) flow velocity U0 is (see ``ChannelGeometry.reference_height``)
U0_REFERENCES = ("inlet", "body_start")
#: what U0 is, for help texts and long names (the factor is ``Model.flow_factor``)
U0_MEANING = ("reference flow velocity U0: the inlet flow per unit depth of the half channel over the "
              "channel's rest half-height H at U0_reference (body_start: H(0) = H0 - a(0); inlet: H0)")
#: impact laws (see ``contact.py``)
CONTACT_LAWS = ("hertz_sphere", "hertz_cylinder", "collision_spring")
#: subglottal boundary conditions (see ``airways.py``)
INLETS = ("flow", "cavity", "pressure")


def check_range(name: str, value: Any, unit: str, lo: float | None = None,
                 hi: float | None = None, lo_open: bool = True, hi_open: bool = False) -> None:
    """Raise ParameterError unless ``lo < value (<=) hi`` and value is finite."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} = {value!r} is not allowed: must be a number") from None
    bad = not math.isfinite(v)
    if lo is not None and (v <= lo if lo_open else v < lo):
        bad = True
    if hi is not None and (v >= hi if hi_open else v > hi):
        bad = True
    if bad:     # the message is built only for a value that fails (validation runs per model build)
        desc = []
        if lo is not None:
            desc.append(f"{'>' if lo_open else '>='} {lo:g}")
        if hi is not None:
            desc.append(f"{'<' if hi_open else '<='} {hi:g}")
        rng = " and ".join(desc) if desc else "finite"
        u = f" {unit}" if unit else ""
        raise ParameterError(f"{name} = {value!r}{u} is out of range: must be {rng}{u}")


def _check_choice(name: str, value: Any, choices: tuple[str, ...]) -> None:
    if value not in choices:
        raise ParameterError(f"{name} = {value!r} is not allowed: must be one of {', '.join(choices)}")


@dataclass(frozen=True)
class GeometryParams:
    """Channel and fold geometry (seed section 2.6, Fig. 1).

    L : length of the central (vibrating) part [m]
    l_over_L, L1_over_L, L0_over_L, L2_over_L : spring half-spacing l, spring centre L1,
        upstream L0 and downstream L2 extension lengths, as fractions of L [-]
    gap : half-gap g at rest, i.e. H0 - max a(x) [m]; H0 follows from it
    h : channel depth (fold length, perpendicular to the flow) [m]
    shape : reconstruction of eq. (11): ``c1_refit``, ``shifted_constant`` or ``keep_curvature``
    shape_scale : factor on the fold's height profile a(x) (1 = measured shape) [-]
    """
    L: float = 8.64e-3
    l_over_L: float = 0.315
    L1_over_L: float = 0.5
    L0_over_L: float = 0.5
    L2_over_L: float = 0.25
    gap: float = 0.25e-3
    h: float = 10e-3
    shape: str = "c1_refit"
    shape_scale: float = 1.0

    def validate(self) -> None:
        check_range("L", self.L, "m", 0, 0.1)
        check_range("l_over_L", self.l_over_L, "", 0, 0.5)
        check_range("L1_over_L", self.L1_over_L, "", 0, 1, hi_open=True)
        if self.L1_over_L - self.l_over_L < 0 or self.L1_over_L + self.l_over_L > 1:
            raise ParameterError(
                f"l_over_L = {self.l_over_L!r} with L1_over_L = {self.L1_over_L!r} puts a spring outside "
                "the body: must have 0 <= L1_over_L - l_over_L and L1_over_L + l_over_L <= 1")
        check_range("L0_over_L", self.L0_over_L, "", 0, 10)
        check_range("L2_over_L", self.L2_over_L, "", 0, 10)
        check_range("gap", self.gap, "m", 0, 5e-3)
        check_range("h", self.h, "m", 0, 0.1)
        _check_choice("shape", self.shape, SHAPE_RECONSTRUCTIONS)
        check_range("shape_scale", self.shape_scale, "", 0, 1.3)

    @property
    def l(self) -> float:
        """Half the distance between the two springs [m]."""
        return self.l_over_L * self.L

    @property
    def L1(self) -> float:
        """Position of the spring centre (reference point of rotation) [m]."""
        return self.L1_over_L * self.L

    @property
    def L0(self) -> float:
        """Length of the upstream extension [m]."""
        return self.L0_over_L * self.L

    @property
    def L2(self) -> float:
        """Length of the downstream extension [m]."""
        return self.L2_over_L * self.L


@dataclass(frozen=True)
class StructureParams:
    """Mass, stiffness and damping of the 2-DOF body.

    rho_tissue : tissue density [kg/m^3]; mass, static moment and inertia follow from the shape
    f1, f2 : in-vacuo natural frequencies [Hz] that the two springs are tuned to (f1 < f2)
    df1, df2 : 3 dB half-power bandwidths of the two resonances [Hz]
    rotary_inertia : if true, the moment of inertia includes the in-plane term rho_t h int a^3/3 dx
        of a rigid rotation about the wall point (L1, 0) (tissue moving along x); if false only the
        vertical motion w(x) carries kinetic energy (see ``structure.py``)
    """
    rho_tissue: float = 1020.0
    f1: float = 100.0
    f2: float = 180.0
    df1: float = 23.0
    df2: float = 29.0
    rotary_inertia: bool = False

    def validate(self) -> None:
        check_range("rho_tissue", self.rho_tissue, "kg/m^3", 0, 1e5)
        check_range("f1", self.f1, "Hz", 0, 1e4)
        check_range("f2", self.f2, "Hz", 0, 1e4)
        if not self.f2 > self.f1:
            raise ParameterError(f"f2 = {self.f2!r} Hz is out of range: must be > f1 = {self.f1!r} Hz")
        check_range("df1", self.df1, "Hz", 0, None, lo_open=False)
        check_range("df2", self.df2, "Hz", 0, None, lo_open=False)
        if not isinstance(self.rotary_inertia, bool):
            raise ParameterError(f"rotary_inertia = {self.rotary_inertia!r} is not allowed: must be true or false")


@dataclass(frozen=True)
class FluidParams:
    """Air and flow-separation parameters.

    rho : air density [kg/m^3]
    nu : kinematic viscosity [m^2/s]
    eta : flow-separation constant of eq. (8), H(x_FS)/g = eta [-]
    viscous : viscous term of the momentum equation: ``poiseuille`` (-k_P nu u/H^2, the loss of
        eq. 6), ``laplacian`` (nu d2u/dx2, eq. 4 as printed), ``both`` or ``none``
    poiseuille_coefficient : k_P of the Poiseuille loss [-]: 12 as printed in eq. (6); 3 is the
        fully developed value for the symmetric channel of height 2H
    U0_reference : the point whose velocity U0 is: ``inlet`` (x = -L0, height H0: the flow rate
        U0 H0 of eq. 6) or ``body_start`` (x = 0, the body's leading edge: u = U0 there, eq. 7).
        The flow rate is U0 times the channel height at that point *at rest*, a constant for a
        constant U0 (see ``Model.flow_factor``)
    """
    rho: float = 1.2
    nu: float = 1.58e-5
    eta: float = 1.1
    viscous: str = "poiseuille"
    poiseuille_coefficient: float = 12.0
    U0_reference: str = "inlet"

    def validate(self) -> None:
        check_range("rho", self.rho, "kg/m^3", 0, 1e4)
        check_range("nu", self.nu, "m^2/s", 0, 1.0, lo_open=False)
        check_range("eta", self.eta, "", 1.0, 50.0, lo_open=False)
        _check_choice("viscous", self.viscous, VISCOUS_MODELS)
        check_range("poiseuille_coefficient", self.poiseuille_coefficient, "", 0, 1e3, lo_open=False)
        _check_choice("U0_reference", self.U0_reference, U0_REFERENCES)


@dataclass(frozen=True)
class ContactParams:
    """Hertz impact model, eq. (10).

    kH : Hertz constant [N m^-3/2] (used unless ``kH_from_material``)
    E : Young modulus of the tissue [Pa]
    poisson : Poisson ratio [-]
    kH_from_material : if true, kH = (4/3) E/(1 - poisson^2) sqrt(r) with r the radius of curvature
        of the fold at its peak; otherwise the given kH, and the stress uses the effective modulus
        E* = 3 kH / (4 sqrt(r)) implied by it, so force and stress always agree
    closed_static_pressure : if true, while the glottis is closed the subglottal pressure of the
        steady flow (eq. 6, rest geometry) acts on the fold upstream of the contact line
    contact_law : ``hertz_sphere`` (eq. 10, F = kH delta^1.5), ``hertz_cylinder`` (line contact over
        the depth h, F = (pi/4) E* h delta with the same E*) or ``collision_spring`` (a linear spring
        F = collision_factor (k1 + k2) delta, in the manner of Ishizaka & Flanagan 1972); see ``contact.py``
    collision_factor : stiffness of the collision spring over the lift stiffness k1 + k2 [-] (only
        with ``contact_law = "collision_spring"``; 3 is Ishizaka & Flanagan's h = 3k)
    """
    kH: float = 304.0
    E: float = 8e3
    poisson: float = 0.4
    closed_static_pressure: bool = False
    kH_from_material: bool = False
    contact_law: str = "hertz_sphere"
    collision_factor: float = 3.0

    def validate(self) -> None:
        check_range("kH", self.kH, "N m^-3/2", 0, 1e9, lo_open=False)
        check_range("E", self.E, "Pa", 0, 1e12)
        check_range("poisson", self.poisson, "", -1.0, 0.5, hi_open=True)
        for name in ("closed_static_pressure", "kH_from_material"):
            if not isinstance(getattr(self, name), bool):
                raise ParameterError(f"{name} = {getattr(self, name)!r} is not allowed: must be true or false")
        _check_choice("contact_law", self.contact_law, CONTACT_LAWS)
        check_range("collision_factor", self.collision_factor, "", 0, 1e6)


@dataclass(frozen=True)
class NumericsParams:
    """Discretisation of the coupled solver.

    n_body : grid cells on the vibrating part [0, L] (the extensions get the same spacing) [-]
    throat_refine : extra refinement factor of the grid around the narrowest point [-]
    dt : output sample interval (x output_every) and, with rtol = 0, the fixed RK4 step [s]
    rtol : relative error tolerance per step of the error-controlled Dormand-Prince 5(4) integrator
        (absolute: rtol x a characteristic size of each state component); 0 takes fixed RK4 steps of
        dt instead (the former method) [-]
    g_closure : closure gap: below it the glottis counts as closed and the flow stops [m]
    event_tol : tolerance on the time of closure/opening/impact/release events [s]
    near_closure_substeps : with rtol = 0, sub-steps per step while open with g < 4 g_closure (1 = off) [-]
    """
    n_body: int = 64
    throat_refine: int = 8
    dt: float = 2e-5
    g_closure: float = 0.02e-3
    event_tol: float = 1e-9
    near_closure_substeps: int = 8
    rtol: float = 3e-6

    def validate(self) -> None:
        for name in ("n_body", "throat_refine", "near_closure_substeps"):
            v = getattr(self, name)
            if isinstance(v, bool) or not float(v).is_integer():
                raise ParameterError(f"{name} = {v!r} is out of range: must be a whole number")
        check_range("n_body", self.n_body, "", 8, 20000, lo_open=False)
        check_range("throat_refine", self.throat_refine, "", 1, 256, lo_open=False)
        check_range("dt", self.dt, "s", 0, 1e-3)
        check_range("g_closure", self.g_closure, "m", 0, 1e-3, lo_open=False)
        check_range("event_tol", self.event_tol, "s", 0, 1e-5)
        check_range("near_closure_substeps", self.near_closure_substeps, "", 1, 1000, lo_open=False)
        check_range("rtol", self.rtol, "", 0, 1e-2, lo_open=False)


@dataclass(frozen=True)
class AirwayParams:
    """Sub- and supraglottal airways (see ``airways.py``).

    inlet : subglottal boundary condition: ``flow`` (the seed's rigid source, Q_in = U0 QF with
        QF = ``Model.flow_factor``, the rest height at ``U0_reference``),
        ``cavity`` (a flow source U0 feeding a subglottal volume V_sub) or ``pressure`` (a lung
        pressure P_lung behind R_sub and L_sub)
    V_sub : subglottal volume of the cavity inlet [m^3]; compliance V_sub / (rho c_air^2)
    c_air : speed of sound [m/s]
    P_lung : lung pressure of the pressure inlet [Pa] (``simulate --P-lung`` overrides it)
    R_sub, L_sub : subglottal (tracheal) resistance [Pa s/m^3] and inertance [kg/m^4]
    R_supra, L_supra : supraglottal load, p_FS = R_supra U_FS + L_supra dU_FS/dt [Pa s/m^3, kg/m^4]
    g_min : for the cavity and pressure inlets, the gap below which the glottis counts as closed
        (the flow, already near zero there, is set to zero) [m]; a numerical regularisation whose
        limit g_min -> 0 exists with the slip-corrected loss (default 4 nm, chosen by the
        convergence study in docs/airways.md); the flow inlet uses g_closure
    tau_fraction : for the cavity and pressure inlets, where this fraction of the relaxation time
        tau of Q_in (inertance / resistance, which vanishes at closure) is below the RK4 step, the
        stiff step below is taken instead [-]
    gap_fraction : there, linearly implicit (Rosenbrock-W) steps advance the gap g by at most this
        fraction of itself [-] (at most 0.5: 1 blew up); 0 takes RK4 sub-steps of tau_fraction tau
        instead (the former scheme).  The error-controlled integrator (rtol > 0), whose steps take
        their Jacobian where they are stiffest, advances it by up to twice this (at most 0.5)
    mean_free_path : for the cavity and pressure inlets, the mean free path of the air lambda [m]
        of the first-order slip correction of the Poiseuille loss, k_P nu u / (H (H + 3 lambda))
        (plane Poiseuille flow with Maxwell slip, channel height 2H); default 6.8e-8 m, air at
        20 C and 1 atm; 0 is the continuum loss.  It makes the squeeze-film impulse at closure
        finite, so that the closure converges as g_min -> 0 (docs/airways.md, closure)
    """
    inlet: str = "flow"
    V_sub: float = 5e-5
    c_air: float = 343.0
    P_lung: float = 800.0
    R_sub: float = 0.0
    L_sub: float = 0.0
    R_supra: float = 0.0
    L_supra: float = 0.0
    g_min: float = 4e-9
    tau_fraction: float = 1.0
    gap_fraction: float = 0.25
    mean_free_path: float = 6.8e-8

    def validate(self) -> None:
        _check_choice("inlet", self.inlet, INLETS)
        check_range("V_sub", self.V_sub, "m^3", 0, 1.0)
        check_range("c_air", self.c_air, "m/s", 0, 1e4)
        check_range("P_lung", self.P_lung, "Pa", 0, 1e5, lo_open=False)
        for name in ("R_sub", "R_supra"):
            check_range(name, getattr(self, name), "Pa s/m^3", 0, 1e12, lo_open=False)
        for name in ("L_sub", "L_supra"):
            check_range(name, getattr(self, name), "kg/m^4", 0, 1e8, lo_open=False)
        check_range("g_min", self.g_min, "m", 0, 1e-3)
        check_range("tau_fraction", self.tau_fraction, "", 0, 2.5)
        check_range("gap_fraction", self.gap_fraction, "", 0, 0.5, lo_open=False)
        check_range("mean_free_path", self.mean_free_path, "m", 0, 1e-5, lo_open=False)


#: parameters that act only with some inlets (every other parameter acts with all three):
#: the cavity's volume and speed of sound, the lung source and trachea of the pressure inlet,
#: the closure regularisation of the airway inlets, and the flow inlet's closure switch
INLET_ONLY = {
    "V_sub": ("cavity",), "c_air": ("cavity",),
    "P_lung": ("pressure",), "R_sub": ("pressure",), "L_sub": ("pressure",),
    "g_min": ("cavity", "pressure"), "tau_fraction": ("cavity", "pressure"),
    "mean_free_path": ("cavity", "pressure"), "gap_fraction": ("cavity", "pressure"),
    "g_closure": ("flow",), "closed_static_pressure": ("flow",),
}


def inapplicable(params: "ModelParams", names) -> list[tuple[str, tuple[str, ...]]]:
    """``(name, inlets it acts with)`` for each of ``names`` that has no effect with the inlet of
    ``params`` (see ``INLET_ONLY``)."""
    inlet = params.airways.inlet
    return [(n, INLET_ONLY[n]) for n in names if n in INLET_ONLY and inlet not in INLET_ONLY[n]]


def inlet_message(name: str, value: str, inlet: str, allowed: tuple[str, ...]) -> str:
    """The one line that says a parameter has no effect with ``inlet``."""
    return (f"{name} = {value} has no effect with inlet = {inlet!r}: it applies to inlet = "
            f"{' / '.join(repr(a) for a in allowed)} only (set inlet = {' or '.join(allowed)}, or drop {name})")


def check_inlet_applies(params: "ModelParams", names) -> None:
    """ParameterError for the first of the explicitly set parameter ``names`` (``--set``, a
    study's ``[fixed]``) that has no effect with the inlet of ``params``: one line naming the
    parameter, its value and the inlet(s) it acts with.  Values a preset carries are not checked
    (every preset carries them all)."""
    bad = inapplicable(params, names)
    if bad:
        name, allowed = bad[0]
        unit = PARAM_UNITS.get(name, "")
        value = f"{params.flat()[name]!r}" + (f" {unit}" if unit and unit != "1" else "")
        raise ParameterError(inlet_message(name, value, params.airways.inlet, allowed))

_GROUPS = ("geometry", "structure", "fluid", "contact", "numerics", "airways")

#: SI unit of every flat parameter ("1" for dimensionless, "" for words and switches)
PARAM_UNITS = {
    "L": "m", "l_over_L": "1", "L1_over_L": "1", "L0_over_L": "1", "L2_over_L": "1", "gap": "m",
    "h": "m", "shape": "", "shape_scale": "1", "rho_tissue": "kg/m^3", "f1": "Hz", "f2": "Hz",
    "df1": "Hz", "df2": "Hz", "rho": "kg/m^3", "nu": "m^2/s", "eta": "1", "viscous": "",
    "poiseuille_coefficient": "1", "kH": "N m^-3/2", "E": "Pa", "poisson": "1",
    "closed_static_pressure": "", "kH_from_material": "", "n_body": "1", "throat_refine": "1",
    "dt": "s", "g_closure": "m", "event_tol": "s", "near_closure_substeps": "1",
    "rtol": "1",
    "U0_reference": "", "contact_law": "", "collision_factor": "1", "rotary_inertia": "",
    "inlet": "", "V_sub": "m^3", "c_air": "m/s", "P_lung": "Pa", "R_sub": "Pa s/m^3", "L_sub": "kg/m^4",
    "R_supra": "Pa s/m^3", "L_supra": "kg/m^4", "g_min": "m", "tau_fraction": "1", "gap_fraction": "1",
    "mean_free_path": "m",
}


@dataclass(frozen=True)
class ModelParams:
    """All parameters of one model instance; ``name`` says which preset it came from."""
    geometry: GeometryParams = field(default_factory=GeometryParams)
    structure: StructureParams = field(default_factory=StructureParams)
    fluid: FluidParams = field(default_factory=FluidParams)
    contact: ContactParams = field(default_factory=ContactParams)
    numerics: NumericsParams = field(default_factory=NumericsParams)
    airways: AirwayParams = field(default_factory=AirwayParams)
    name: str = "custom"

    def validate(self) -> "ModelParams":
        """Check every value; return self so calls can be chained."""
        for g in _GROUPS:
            _validate_group(getattr(self, g))
        return self.check_across()

    def check_across(self) -> "ModelParams":
        """The checks of ``validate`` between groups (gap against g_closure and g_min), for a set
        whose groups are each valid; return self."""
        gc, gap = self.numerics.g_closure, self.geometry.gap
        if gc >= 0.5 * gap:
            raise ParameterError(
                f"g_closure = {gc!r} m is out of range for gap = {gap!r} m: must be < gap/2 = {0.5 * gap:g} m "
                "(the glottis would count as closed at rest)")
        if self.airways.g_min >= 0.5 * gap:
            raise ParameterError(f"g_min = {self.airways.g_min!r} m is out of range for gap = {gap!r} m: "
                                 f"must be < gap/2 = {0.5 * gap:g} m")
        return self

    # -- flat access -------------------------------------------------------------------------
    @staticmethod
    def names() -> dict[str, str]:
        """Map of every flat parameter name to its group."""
        return dict(_flat_names())

    def get(self, name: str) -> Any:
        group = _flat_names().get(name)
        if group is None:
            raise ParameterError(f"unknown parameter {name!r}: known are {', '.join(sorted(_flat_names()))}")
        return getattr(getattr(self, group), name)

    def with_overrides(self, overrides: Mapping[str, Any]) -> "ModelParams":
        """A copy with flat-named values replaced (strings are converted to the field's type).

        Raises ParameterError for unknown names or values that do not convert; the result is
        validated.
        """
        names = _flat_names()
        per_group: dict[str, dict[str, Any]] = {}
        for key, value in overrides.items():
            group = names.get(key)
            if group is None:
                raise ParameterError(
                    f"unknown parameter {key!r}: known are {', '.join(sorted(names))}")
            current = getattr(getattr(self, group), key)
            per_group.setdefault(group, {})[key] = _convert(key, value, current)
        new = self
        for group, vals in per_group.items():
            new = replace(new, **{group: replace(getattr(new, group), **vals)})
        return new.validate()

    def flat(self) -> dict[str, Any]:
        """Every parameter under its flat name."""
        out: dict[str, Any] = {}
        for g in _GROUPS:
            out.update(dataclasses.asdict(getattr(self, g)))
        return out


@lru_cache(maxsize=1)
def _flat_names() -> dict[str, str]:
    out = {}
    for g in _GROUPS:
        cls = {"geometry": GeometryParams, "structure": StructureParams, "fluid": FluidParams,
               "contact": ContactParams, "numerics": NumericsParams, "airways": AirwayParams}[g]
        for f in fields(cls):
            out[f.name] = g
    return out


def _validate_group(group) -> None:
    """``group.validate()``, once per distinct group value: a sweep's points share most groups
    (an eta x gap grid changes only fluid and geometry), so each is checked once, not at every
    point and again in ``Model.from_params``.  The key is the group's value and the types of its
    fields (frozen dataclasses; 1 and 1.0 are equal but not the same input); a group that fails
    raises every time (exceptions are not cached)."""
    try:
        key = (group, tuple(type(v) for v in group.__dict__.values()))
        hash(key)
    except (TypeError, AttributeError):   # an unhashable field: check it directly
        group.validate()
        return
    _validated(key)


@lru_cache(maxsize=4096)
def _validated(key) -> bool:
    key[0].validate()
    return True


def _convert(name: str, value: Any, current: Any) -> Any:
    """Convert a (possibly string) override to the type of the current value."""
    if isinstance(current, bool):
        if isinstance(value, bool):
            return value
        s = str(value).strip().lower()
        if s in ("1", "true", "yes", "on"):
            return True
        if s in ("0", "false", "no", "off"):
            return False
        raise ParameterError(f"{name} = {value!r} is not allowed: must be true or false")
    if isinstance(current, int):
        try:
            f = float(value)
        except (TypeError, ValueError):
            raise ParameterError(f"{name} = {value!r} is not allowed: must be a whole number") from None
        if not math.isfinite(f) or not f.is_integer():
            raise ParameterError(f"{name} = {value!r} is not allowed: must be a whole number")
        return int(f)
    if isinstance(current, float):
        try:
            return float(value)
        except (TypeError, ValueError):
            raise ParameterError(f"{name} = {value!r} is not allowed: must be a number") from None
    return str(value)
