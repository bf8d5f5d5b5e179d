"""Study files: a parameter grid over the model and what to compute at each point.

A study is a TOML file (parsed with :mod:`tomllib`)::

    title = "Threshold over eta and gap"
    preset = "sidlof2005"

    [fixed]                       # overrides of the preset, applied to every point
    n_body = 48                   # dimensionless numbers may be bare
    h = {value = 10, unit = "mm"} # everything else carries a unit

    [axes.eta]                    # one grid dimension per table, in file order
    values = [1.1, 1.5, 2.0]
    unit = "1"

    [axes.gap]
    start = 0.1
    stop = 0.5
    num = 5
    spacing = "linear"            # or "log"
    unit = "mm"

    [threshold]                   # U0_crit, f_crit, kind, P_sub_crit at every point
    U0_range = {start = 0.05, stop = 10.0, unit = "m/s"}
    tol = {value = 1e-4, unit = "m/s"}
    criticality = "none"          # "none" (fast), "lyapunov" or "ramp"
    sensitivities = ["eta"]       # optional: dU0_crit_d<name> (docs/sensitivity.md)

    [nonlinear]                   # time integrations and their vibration measures
    U0_ratio = [1.2]              # U0 / U0_crit (needs [threshold]); or
    # U0 = {values = [2.5, 3.0], unit = "m/s"}
    # inlet = pressure: P_lung_ratio = [1.1] (P_lung / P_lung_crit) or P_lung = {values = [...], unit = "Pa"}
    duration = {value = 0.1, unit = "s"}
    initial = "equilibrium"
    measures = ["F0", "amplitude", "max_glottal_area", "peak_impact_stress", "regular"]
    where = {gap = {values = [0.3], unit = "mm"}}   # optional: runs only on part of the grid

Every axis and every override is converted to SI here, once; an unknown parameter, a unit that
does not fit the parameter, an empty or malformed range raises :class:`StudyError`, whose message
names the offending entry.  Axes may be any flat model parameter (``ModelParams.names()``) or the
derived ``frequency_scale``, a factor on both ``f1`` and ``f2`` of the base (preset + fixed).
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .. import __version__
from ..physics.families import is_family
from ..physics.params import PARAM_UNITS as MODEL_PARAM_UNITS
from ..physics.params import ModelParams, ParameterError, check_inlet_applies, inapplicable, inlet_message
from .units import PARAM_LONG_NAMES, PARAM_UNITS, StudyError, UNIT_FACTORS, to_si


#: vibration measures recorded by default for nonlinear runs
DEFAULT_MEASURES = ("F0", "amplitude", "max_glottal_area", "peak_impact_stress", "regular")
DERIVED_AXES = ("frequency_scale",)
_TOP_KEYS = {"title", "description", "preset", "chunk_size", "fixed", "axes", "threshold", "nonlinear",
             "bifurcation", "sensitivity"}


@dataclass(frozen=True)
class Axis:
    """One grid dimension: a parameter name, its values in SI and how they were given."""
    name: str
    values: tuple[float, ...]
    unit: str
    spacing: str = "list"
    given_unit: str = ""

    @property
    def long_name(self) -> str:
        return PARAM_LONG_NAMES.get(self.name, self.name)


@dataclass(frozen=True)
class ThresholdSpec:
    """Arguments of :func:`phonation_sweep.solvers.threshold.find_threshold` at every point.

    Values the study does not give are find_threshold's own defaults (read from its signature),
    except ``criticality``, which defaults to ``none`` here (the fast choice for sweeps).
    """
    U0_range: tuple[float, float]
    tol: float
    criticality: str = "none"
    sensitivities: tuple[str, ...] = ()     # names for dU0_crit_d<name> (sensitivity_study.py)

    def kwargs(self) -> dict[str, Any]:
        kw = {"U0_range": self.U0_range, "tol": self.tol, "criticality": self.criticality}
        return {**kw, "sensitivities": list(self.sensitivities)} if self.sensitivities else kw


@dataclass(frozen=True)
class NonlinearSpec:
    """Nonlinear runs at every point: at absolute ``U0`` [m/s] or at ``U0_ratio`` x U0_crit; for the
    pressure inlet (``drive`` = ``P_lung``) at absolute ``P_lung`` [Pa] or ``P_lung_ratio`` x P_lung_crit."""
    run_values: tuple[float, ...]
    relative: bool
    duration: float
    options: tuple[tuple[str, Any], ...] = ()
    measures: tuple[str, ...] = DEFAULT_MEASURES
    where: tuple[tuple[str, tuple[float, ...]], ...] = ()
    drive: str = "U0"

    def applies(self, values: Mapping[str, float]) -> bool:
        """True if the runs are wanted at axis values ``values`` (every ``where`` axis matches)."""
        return all(values[name] in vals for name, vals in self.where)

    @property
    def run_dim(self) -> str:
        return f"{self.drive}_ratio" if self.relative else self.drive

    def kwargs(self) -> dict[str, Any]:
        return dict(self.options)


@dataclass(frozen=True)
class Study:
    """A parsed, validated study: base parameters, axes (SI), what to compute, chunking."""
    title: str
    preset: str
    fixed: tuple[tuple[str, Any], ...]
    axes: tuple[Axis, ...]
    threshold: ThresholdSpec | None
    nonlinear: NonlinearSpec | None
    chunk_size: int
    spec_text: str = ""
    description: str = ""
    name: str = "study"
    source_text: str = ""
    base: ModelParams = field(default=None, repr=False, compare=False)
    bifurcation: Any = None   # bifurcation_study.BifurcationSpec (periodic-orbit branch per point)

    # -- grid --------------------------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(a.values) for a in self.axes)

    @property
    def dims(self) -> tuple[str, ...]:
        return tuple(a.name for a in self.axes)

    @property
    def n_points(self) -> int:
        return int(np.prod(self.shape, dtype=np.int64))

    @property
    def n_chunks(self) -> int:
        return -(-self.n_points // self.chunk_size)

    def chunk_indices(self, k: int) -> range:
        """Flat (C-order) point indices of chunk ``k``."""
        return range(k * self.chunk_size, min((k + 1) * self.chunk_size, self.n_points))

    def point(self, flat_index: int) -> dict[str, float]:
        """Axis values (SI) of the point with C-order index ``flat_index``."""
        idx = np.unravel_index(flat_index, self.shape)
        return {a.name: a.values[i] for a, i in zip(self.axes, idx)}

    def params_at(self, values: Mapping[str, float]) -> ModelParams:
        """The model parameters at axis values ``values`` (SI): the base, with ``frequency_scale``
        applied to the base f1 and f2, then the other axes.  Raises ParameterError if invalid."""
        over = {k: v for k, v in values.items() if k not in DERIVED_AXES}
        if "frequency_scale" in values:
            s = values["frequency_scale"]
            over["f1"] = self.base.structure.f1 * s
            over["f2"] = self.base.structure.f2 * s
        return self.base.with_overrides(over)

    @property
    def spec_hash(self) -> str:
        """Hash of everything that decides the results and the chunking (not the title)."""
        return hashlib.sha256(self.spec_text.encode()).hexdigest()[:16]


# ---------------------------------------------------------------------------------------------
def _default_chunk_size(n: int, threshold, nonlinear, bifurcation, base) -> int:
    """Points per task when the study does not say.  Threshold points of the seed's flow inlet
    without criticality or sensitivities cost a few ms, while each chunk costs the client a store
    write (both measured in docs/performance.md's generated blocks): at least 16 chunks of at
    most 400 points keep the per-chunk costs a small part of a 10^4-point map.  Anything dearer
    per point: at least 32 chunks of at most 100 points, 4 with nonlinear runs."""
    cheap = (nonlinear is None and bifurcation is None and threshold is not None and threshold.criticality == "none"
             and not threshold.sensitivities and not is_family(base) and base.airways.inlet == "flow")
    if cheap:
        return max(1, min(400, math.ceil(n / 16)))
    return max(1, min(100 if nonlinear is None else 4, math.ceil(n / 32)))


def load_study(path: str | Path) -> Study:
    """Read and validate a study file; StudyError for any problem, naming it."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise StudyError(f"cannot read study file {str(path)!r}: {exc.strerror}") from None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise StudyError(f"{path}: malformed TOML: {exc}") from None
    try:
        study = parse_study(raw, name=path.stem)
    except StudyError as exc:
        raise StudyError(f"{path}: {exc}") from None
    return dataclasses.replace(study, source_text=text)


def parse_study(raw: Mapping[str, Any], name: str = "study") -> Study:
    """Validate a study given as a dict (the parsed TOML); see the module docstring."""
    from ..physics.presets import get_preset

    unknown = set(raw) - _TOP_KEYS
    if unknown:
        raise StudyError(f"unknown top-level key(s) {', '.join(sorted(unknown))}: "
                         f"allowed are {', '.join(sorted(_TOP_KEYS))}")
    if "sensitivity" in raw:     # sweeps/sensitivity_study.py takes the table out before parsing the rest
        raise StudyError("a [sensitivity] study is a screening: run it with 'phonation-sweep sensitivity FILE'")
    preset = raw.get("preset", "sidlof2005")
    try:
        base = get_preset(preset)
    except ParameterError as exc:
        raise StudyError(str(exc)) from None
    fixed = {k: _fixed_value(k, v) for k, v in _table(raw, "fixed").items()}
    try:
        base = base.with_overrides(fixed)
    except ParameterError as exc:
        raise StudyError(f"[fixed]: {exc}") from None

    axes_raw = _table(raw, "axes")
    if not axes_raw:
        raise StudyError("no [axes.NAME] table: a study needs at least one axis")
    axes = tuple(_axis(k, v) for k, v in axes_raw.items())
    names = [a.name for a in axes]
    if "frequency_scale" in names and ({"f1", "f2"} & set(names)):
        raise StudyError("axis frequency_scale cannot be combined with an f1 or f2 axis")
    # a parameter the study's inlet ignores (the inlet is the same at every point: it cannot be
    # an axis) is refused here, before any point is computed, rather than giving a cube of copies
    family = is_family(base)    # a model family has no inlets
    try:
        if not family:
            check_inlet_applies(base, list(fixed))
    except ParameterError as exc:
        raise StudyError(f"[fixed]: {exc}") from None
    for name, allowed in ([] if family else inapplicable(base, names)):
        a = axes[names.index(name)]
        f = UNIT_FACTORS[a.unit][a.given_unit]
        raise StudyError(f"axis {inlet_message(name, f'{min(a.values) / f:g}..{max(a.values) / f:g} {a.given_unit}', base.airways.inlet, allowed)}")

    threshold = _threshold(raw["threshold"], base) if "threshold" in raw else None
    nonlinear = _nonlinear(raw["nonlinear"], threshold, axes) if "nonlinear" in raw else None
    if family and ("U0_range" in raw.get("threshold", {}) or (nonlinear is not None and nonlinear.drive == "U0")):
        raise StudyError(f"preset {preset!r} (family {base.family}) is driven by the subglottal pressure: "
                         "[threshold] searches P_sub (no U0_range) and [nonlinear] takes P_lung or P_lung_ratio")
    bifurcation = None
    if "bifurcation" in raw and family:
        raise StudyError(f"[bifurcation] is not available for preset {preset!r} (family {base.family}): "
                         "the orbit continuation needs the seed's model")
    if "bifurcation" in raw:
        from .bifurcation_study import parse_bifurcation
        bifurcation = parse_bifurcation(raw["bifurcation"], inlet=base.airways.inlet)
    if threshold is None and nonlinear is None and bifurcation is None:
        raise StudyError("nothing to compute: add a [threshold] and/or a [nonlinear] table")

    n = int(np.prod([len(a.values) for a in axes]))
    chunk_size = raw.get("chunk_size")
    if chunk_size is None:
        chunk_size = _default_chunk_size(n, threshold, nonlinear, bifurcation, base)
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1:
        raise StudyError(f"chunk_size = {chunk_size!r} is not allowed: must be a whole number >= 1")

    spec = {
        "preset": preset, "fixed": fixed,
        "axes": [{"name": a.name, "unit": a.unit, "values": list(a.values)} for a in axes],
        "threshold": None if threshold is None else {
            "U0_range": list(threshold.U0_range), "tol": threshold.tol, "criticality": threshold.criticality,
            **({"sensitivities": list(threshold.sensitivities)} if threshold.sensitivities else {})},
        "nonlinear": None if nonlinear is None else {
            nonlinear.run_dim: list(nonlinear.run_values), "duration": nonlinear.duration,
            "where": {k: list(v) for k, v in nonlinear.where},
            "options": dict(nonlinear.options), "measures": list(nonlinear.measures)},
        "chunk_size": chunk_size, "version": __version__,
    }
    if bifurcation is not None:
        spec["bifurcation"] = dataclasses.asdict(bifurcation)
    study = Study(title=str(raw.get("title", name)), description=str(raw.get("description", "")),
                  preset=preset, fixed=tuple(fixed.items()), axes=axes, threshold=threshold,
                  nonlinear=nonlinear, chunk_size=chunk_size, name=name, base=base,
                  spec_text=json.dumps(spec, sort_keys=True), bifurcation=bifurcation)
    # check every combination of axis bounds once, so a grid that leaves the allowed range
    # fails at load time rather than as failed points (points can still fail jointly, e.g. f2 < f1)
    for a in axes:
        factor = UNIT_FACTORS[a.unit][a.given_unit]
        for v in (min(a.values), max(a.values)):
            try:
                study.params_at({a.name: v})
            except ParameterError as exc:
                raise StudyError(f"axis {a.name} value {v / factor:g} {a.given_unit}: {exc}") from None
    return study


# -- pieces ------------------------------------------------------------------------------------
def _table(raw: Mapping[str, Any], key: str) -> Mapping[str, Any]:
    v = raw.get(key, {})
    if not isinstance(v, Mapping):
        raise StudyError(f"{key} must be a table ([{key}]), got {type(v).__name__}")
    return v


def _param_unit(name: str, where: str) -> str | None:
    if name not in PARAM_UNITS:
        known = sorted(set(ModelParams.names()) | set(DERIVED_AXES))
        raise StudyError(f"{where}: unknown parameter {name!r}: known are {', '.join(known)}")
    return PARAM_UNITS[name]


def _fixed_value(name: str, v: Any) -> Any:
    si = _param_unit(name, "[fixed]")
    if name in DERIVED_AXES:
        raise StudyError(f"[fixed]: {name!r} is only available as an axis; set f1 and f2 instead")
    what = f"[fixed] {name}"
    if si is None:
        if isinstance(v, Mapping):
            raise StudyError(f"{what}: takes a plain value (no unit), got a table")
        return v
    if isinstance(v, Mapping):
        extra = set(v) - {"value", "unit"}
        if extra or "value" not in v or "unit" not in v:
            raise StudyError(f"{what}: give {{value = ..., unit = \"{si}\"}}")
        return to_si(v["value"], v["unit"], si, what)
    if si == "1":
        return to_si(v, "1", si, what)
    raise StudyError(f"{what} = {v!r} has no unit: write {name} = {{value = {v!r}, unit = \"{si}\"}}")


#: the keys of an axis table: a list of values or a range, and the unit
_AXIS_KEYS = frozenset({"unit", "values", "start", "stop", "num", "spacing"})


def _axis(name: str, spec: Any) -> Axis:
    where = f"axis {name}"
    si = _param_unit(name, where)
    if si is None:
        raise StudyError(f"{where}: {name!r} is not numeric and cannot be an axis")
    if not isinstance(spec, Mapping):
        raise StudyError(f"{where}: must be a table with values/unit or start/stop/num/unit")
    extra = set(spec) - _AXIS_KEYS
    if extra:   # a typo (unti, stpo, step) is named, not mistaken for a missing or a second form
        raise StudyError(f"{where}: unknown key(s) {', '.join(sorted(extra))}: "
                         f"allowed are {', '.join(sorted(_AXIS_KEYS))}")
    if "unit" not in spec:
        raise StudyError(f"{where}: missing unit (SI unit {si!r}), e.g. unit = \"{si}\"")
    unit = spec["unit"]
    to_si(1.0, unit, si, where)  # check the unit before the values
    keys = set(spec) - {"unit"}
    if "values" in spec:
        if keys != {"values"}:
            raise StudyError(f"{where}: give either values or start/stop/num, not both")
        vals = spec["values"]
        if not isinstance(vals, list) or not vals:
            raise StudyError(f"{where}: values must be a non-empty list, got {vals!r}")
        si_vals = [to_si(v, unit, si, where) for v in vals]
        spacing = "list"
    else:
        missing = {"start", "stop", "num"} - keys
        if missing:
            raise StudyError(f"{where}: a range needs start, stop, num (and optional spacing), or give values; "
                             f"missing {', '.join(sorted(missing))}")
        num = spec["num"]
        if isinstance(num, bool) or not isinstance(num, int) or num < 1:
            raise StudyError(f"{where}: num = {num!r} gives an empty range: must be a whole number >= 1")
        start = to_si(spec["start"], unit, si, where)
        stop = to_si(spec["stop"], unit, si, where)
        spacing = spec.get("spacing", "linear")
        if spacing == "linear":
            si_vals = np.linspace(start, stop, num).tolist()
        elif spacing == "log":
            if start <= 0 or stop <= 0:
                raise StudyError(f"{where}: log spacing needs start and stop > 0, got {start:g}, {stop:g} {si}")
            si_vals = np.geomspace(start, stop, num).tolist()
        else:
            raise StudyError(f"{where}: spacing = {spacing!r} is not allowed: must be 'linear' or 'log'")
    if len(set(si_vals)) != len(si_vals):
        raise StudyError(f"{where}: values repeat ({si_vals})")
    if any(not math.isfinite(v) for v in si_vals):
        raise StudyError(f"{where}: values must be finite")
    if name in ("n_body", "throat_refine"):
        if any(not float(v).is_integer() for v in si_vals):
            raise StudyError(f"{where}: values must be whole numbers, got {si_vals}")
    return Axis(name, tuple(float(v) for v in si_vals), si, spacing, str(unit))


def _quantity(v: Any, si: str, what: str) -> float:
    if isinstance(v, Mapping):
        if set(v) != {"value", "unit"}:
            raise StudyError(f"{what}: give {{value = ..., unit = \"{si}\"}}")
        return to_si(v["value"], v["unit"], si, what)
    raise StudyError(f"{what} = {v!r} has no unit: write {{value = {v!r}, unit = \"{si}\"}}")


def _threshold(spec: Any, base=None) -> ThresholdSpec:
    if not isinstance(spec, Mapping):
        raise StudyError("[threshold] must be a table")
    extra = set(spec) - {"U0_range", "tol", "criticality", "sensitivities"}
    if extra:
        raise StudyError(f"[threshold]: unknown key(s) {', '.join(sorted(extra))}: "
                         "allowed are U0_range, tol, criticality, sensitivities")
    defaults = _threshold_defaults()
    U0_range = tuple(float(v) for v in defaults["U0_range"])
    if "U0_range" in spec:
        r = spec["U0_range"]
        if not isinstance(r, Mapping) or set(r) != {"start", "stop", "unit"}:
            raise StudyError('[threshold] U0_range: give {start = ..., stop = ..., unit = "m/s"}')
        U0_range = (to_si(r["start"], r["unit"], "m/s", "[threshold] U0_range"),
                    to_si(r["stop"], r["unit"], "m/s", "[threshold] U0_range"))
        if not 0 < U0_range[0] < U0_range[1]:
            raise StudyError(f"[threshold] U0_range = {U0_range} m/s: must have 0 < start < stop")
    tol = _quantity(spec["tol"], "m/s", "[threshold] tol") if "tol" in spec else float(defaults["tol"])
    if not tol > 0:
        raise StudyError(f"[threshold] tol = {tol!r} m/s is out of range: must be > 0")
    crit = spec.get("criticality", "none")
    if crit not in ("none", "lyapunov", "ramp"):
        raise StudyError(f"[threshold] criticality = {crit!r} is not allowed: must be none, lyapunov or ramp")
    from .sensitivity_columns import parse_threshold_sensitivities
    try:
        sens = parse_threshold_sensitivities(spec.get("sensitivities", []), base)
    except ParameterError as exc:
        raise StudyError(str(exc)) from None
    return ThresholdSpec(U0_range, tol, crit, sens)


def _threshold_defaults() -> dict[str, Any]:
    """Default arguments of find_threshold (so they are written once, there)."""
    import inspect

    from ..solvers.threshold import find_threshold

    return {k: p.default for k, p in inspect.signature(find_threshold).parameters.items()
            if p.default is not inspect.Parameter.empty}


def _nonlinear(spec: Any, threshold: ThresholdSpec | None, axes: tuple[Axis, ...]) -> NonlinearSpec:
    if not isinstance(spec, Mapping):
        raise StudyError("[nonlinear] must be a table")
    allowed = {"U0", "U0_ratio", "P_lung", "P_lung_ratio", "duration", "initial", "perturbation", "output_every",
               "measures", "where"}
    extra = set(spec) - allowed
    if extra:
        raise StudyError(f"[nonlinear]: unknown key(s) {', '.join(sorted(extra))}: "
                         f"allowed are {', '.join(sorted(allowed))}")
    given = [k for k in ("U0", "U0_ratio", "P_lung", "P_lung_ratio") if k in spec]
    if len(given) != 1:
        raise StudyError("[nonlinear]: give exactly one of U0 (absolute, with unit) or U0_ratio (U0/U0_crit), "
                         "or for inlet = pressure P_lung (absolute, with unit) or P_lung_ratio (P_lung/P_lung_crit)")
    drive = "P_lung" if given[0].startswith("P_lung") else "U0"
    if drive == "P_lung":
        spec = {("U0_ratio" if k == "P_lung_ratio" else "U0" if k == "P_lung" else k): v for k, v in spec.items()}
    if "U0_ratio" in spec:
        if threshold is None:
            raise StudyError(f"[nonlinear] {drive}_ratio needs a [threshold] table to find {drive}_crit")
        vals = spec["U0_ratio"]
        if not isinstance(vals, list) or not vals:
            raise StudyError(f"[nonlinear] {drive}_ratio must be a non-empty list, got {vals!r}")
        run_values = [to_si(v, "1", "1", f"[nonlinear] {drive}_ratio") for v in vals]
        relative = True
    else:
        u = spec["U0"]
        si = "Pa" if drive == "P_lung" else "m/s"
        if not isinstance(u, Mapping) or set(u) != {"values", "unit"} or not isinstance(u["values"], list) \
                or not u["values"]:
            raise StudyError(f'[nonlinear] {drive}: give {{values = [...], unit = "{si}"}} with at least one value')
        run_values = [to_si(v, u["unit"], si, f"[nonlinear] {drive}") for v in u["values"]]
        relative = False
    if any(not v > 0 for v in run_values) or len(set(run_values)) != len(run_values):
        raise StudyError(f"[nonlinear] run values {run_values} must be distinct and > 0")
    if "duration" not in spec:
        raise StudyError('[nonlinear]: missing duration, e.g. duration = {value = 0.1, unit = "s"}')
    duration = _quantity(spec["duration"], "s", "[nonlinear] duration")
    if not duration > 0:
        raise StudyError(f"[nonlinear] duration = {duration!r} s is out of range: must be > 0")
    options: dict[str, Any] = {}
    if "initial" in spec:
        if spec["initial"] not in ("rest", "equilibrium"):
            raise StudyError(f"[nonlinear] initial = {spec['initial']!r} is not allowed: must be rest or equilibrium")
        options["initial"] = spec["initial"]
    if "perturbation" in spec:
        options["perturbation"] = _quantity(spec["perturbation"], "m", "[nonlinear] perturbation")
    if "output_every" in spec:
        oe = spec["output_every"]
        if isinstance(oe, bool) or not isinstance(oe, int) or oe < 1:
            raise StudyError(f"[nonlinear] output_every = {oe!r} is not allowed: must be a whole number >= 1")
        options["output_every"] = oe
    measures = spec.get("measures", list(DEFAULT_MEASURES))
    if not isinstance(measures, list) or not measures or not all(isinstance(m, str) for m in measures):
        raise StudyError(f"[nonlinear] measures must be a non-empty list of names, got {measures!r}")
    units = measure_units()
    if units is not None:
        known = [m for m in units if m not in ("state", "nan_reason")]  # state is kept, as run_state
        bad = [m for m in measures if m not in known]
        from ..analysis.measure_catalog import RENAMED_MEASURES
        renamed = [RENAMED_MEASURES[m] for m in bad if m in RENAMED_MEASURES]
        if renamed:
            raise StudyError(f"[nonlinear] measures: {'; '.join(renamed)}")
        if bad:
            raise StudyError(f"[nonlinear] unknown measure(s) {', '.join(bad)}: known are {', '.join(known)}")
    where = _where(spec.get("where", {}), axes)
    return NonlinearSpec(tuple(run_values), relative, duration, tuple(sorted(options.items())),
                         tuple(measures), where, drive)


def _where(spec: Any, axes: tuple[Axis, ...]) -> tuple[tuple[str, tuple[float, ...]], ...]:
    """``where = {gap = {values = [0.25], unit = "mm"}}``: runs only at these grid values."""
    if not isinstance(spec, Mapping):
        raise StudyError('[nonlinear] where must be a table, e.g. where = {gap = {values = [0.25], unit = "mm"}}')
    by_name = {a.name: a for a in axes}
    out = []
    for name, sub in spec.items():
        what = f"[nonlinear] where {name}"
        if name not in by_name:
            raise StudyError(f"{what}: not an axis of the study: axes are {', '.join(by_name)}")
        ax = by_name[name]
        if not isinstance(sub, Mapping) or set(sub) != {"values", "unit"} or not isinstance(sub["values"], list) \
                or not sub["values"]:
            raise StudyError(f'{what}: give {{values = [...], unit = "{ax.given_unit or ax.unit}"}}')
        picked = []
        for v in sub["values"]:
            si = to_si(v, sub["unit"], ax.unit, what)
            grid = np.asarray(ax.values)
            i = int(np.argmin(np.abs(grid - si)))
            if not math.isclose(grid[i], si, rel_tol=1e-9, abs_tol=1e-15):
                raise StudyError(f"{what}: {v!r} {sub['unit']} is not a value of the axis")
            picked.append(float(grid[i]))
        out.append((name, tuple(picked)))
    return tuple(out)


def measure_units() -> dict[str, str] | None:
    """``phonation_sweep.analysis.measures.MEASURE_UNITS`` (name -> unit), or None if not importable."""
    try:
        from ..analysis.measures import MEASURE_UNITS
    except ImportError:
        return None
    return dict(MEASURE_UNITS)
