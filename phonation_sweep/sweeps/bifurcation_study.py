"""The ``[bifurcation]`` section of a study: per grid point the offset of the periodic-orbit
branch and the orbit at a chosen drive (a small piece the study runner calls, kept apart from it).

::

    [bifurcation]
    U0_range = {start = 0.3, stop = 3.0, unit = "m/s"}   # continuation range
    at_U0_ratio = 1.2          # amplitude and F0 of the orbit at U0 / U0_crit; or
    # at_U0 = {value = 2.8, unit = "m/s"}
    max_orbits = 60            # per piece of branch
    fast = true                # quasi-Newton corrector, branch stopped after the fold (default)

    # inlet = "pressure": the drive is the lung pressure (continuation in P_lung)
    # P_lung_range = {start = 10, stop = 3000, unit = "Pa"}
    # at_P_lung_ratio = 1.2    or  at_P_lung = {value = 1500, unit = "Pa"}

Per point: ``U0_offset_fold`` (the fold of the branch from the Hopf point, with the flow inlet the
corner where the orbit first reaches g_closure, so it depends on g_closure; see
docs/bifurcation.md), ``hysteresis_width`` = U0_crit - U0_offset_fold, ``amplitude_at`` and
``F0_at`` of the orbit at the chosen U0 (shot from the branch beyond a smooth fold, else from a
settled run), ``stable_at`` (1/0) and ``bifurcation_status`` (ok / failed / none) with
``bifurcation_message``.  With the pressure inlet the drive is P_lung: ``P_lung_offset_fold``
[Pa] and ``hysteresis_width`` = P_lung_crit - P_lung_offset_fold [Pa].  A failure never raises:
it is flagged at its point.

``fast`` (default true): the branch is corrected by the quasi-Newton corrector of
``continuation.broyden_correct`` and stopped once it has passed the fold and come back up to the
chosen drive; the fold and width agree with the careful branch (``fast = false``: Newton, the
branch to the end of the range) to about 1e-5 relative (docs/bifurcation.md).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

#: per drive: (unit, default range) of the continuation parameter
DRIVES = {"U0": ("m/s", (0.3, 3.0)), "P_lung": ("Pa", (10.0, 3000.0))}
BIFURCATION_STR_VARS = {
    "bifurcation_status": "status of the branch computation (ok, none: no Hopf point, failed)",
    "bifurcation_message": "reason for the status of the branch computation",
}
#: options of the branch in a study (``fast = true``): quasi-Newton corrector (docs/bifurcation.md)
FAST = {"quasi_newton": True}
_KEYS = {"fast", "max_orbits"} | \
    {k.format(d) for d in DRIVES for k in ("{}_range", "at_{}_ratio", "at_{}")}


def bifurcation_vars(drive: str = "U0") -> dict[str, tuple[str, str]]:
    """(units, long_name) of the per-point variables for the drive ``U0`` or ``P_lung``."""
    unit = DRIVES[drive][0]
    return {
        f"{drive}_offset_fold": (unit, "fold of the periodic-orbit branch from the Hopf point (offset of vibration)"),
        "hysteresis_width": (unit, f"{drive}_crit - {drive}_offset_fold"),
        "amplitude_at": ("m", f"amplitude (half peak-to-peak gap) of the orbit at the chosen {drive}"),
        "F0_at": ("Hz", f"F0 of the orbit at the chosen {drive}"),
        "stable_at": ("1", f"orbit at the chosen {drive} stable (1) or not (0)"),
    }


#: the variables with the drive U0 (flow and cavity inlets)
BIFURCATION_VARS = bifurcation_vars("U0")


@dataclass(frozen=True)
class BifurcationSpec:
    """range: the continuation range of the drive (U0 [m/s] or P_lung [Pa]); at: the drive of the
    orbit whose amplitude and F0 are reported (absolute, or a factor of the threshold value if
    ``relative``)."""
    U0_range: tuple[float, float] = (0.3, 3.0)
    at: float = 1.2
    relative: bool = True
    max_orbits: int = 60
    fast: bool = True
    drive: str = "U0"

    @property
    def variables(self) -> dict[str, tuple[str, str]]:
        return bifurcation_vars(self.drive)


def parse_bifurcation(spec: Any, inlet: str | None = None) -> BifurcationSpec:
    """Validate the ``[bifurcation]`` table (StudyError naming the entry).  ``inlet``: the study's
    inlet, which decides the drive (P_lung for ``pressure``, else U0); None: from the keys."""
    from .units import StudyError, to_si

    if not isinstance(spec, Mapping):
        raise StudyError("[bifurcation] must be a table")
    extra = set(spec) - _KEYS
    if extra:
        raise StudyError(f"[bifurcation]: unknown key(s) {', '.join(sorted(extra))}: allowed are "
                         f"{', '.join(sorted(_KEYS))}")
    by_keys = {d for d in DRIVES for k in spec if k.startswith(d) or k.startswith(f"at_{d}")}
    if len(by_keys) > 1:
        raise StudyError("[bifurcation]: give U0 keys or P_lung keys, not both")
    drive = ("P_lung" if inlet == "pressure" else "U0") if inlet is not None else \
        (by_keys.pop() if by_keys else "U0")
    if by_keys and drive not in by_keys:
        raise StudyError(f"[bifurcation]: {next(iter(by_keys))} keys are not allowed with inlet = {inlet}: "
                         f"its drive is {drive} (give {drive}_range, at_{drive}_ratio or at_{drive})")
    unit = DRIVES[drive][0]
    lo, hi = DRIVES[drive][1]
    key = f"{drive}_range"
    if key in spec:
        r = spec[key]
        if not isinstance(r, Mapping) or not {"start", "stop", "unit"} <= set(r):
            raise StudyError(f'[bifurcation] {key}: give {{start = ..., stop = ..., unit = "{unit}"}}')
        lo = to_si(r["start"], r["unit"], unit, f"[bifurcation] {key}")
        hi = to_si(r["stop"], r["unit"], unit, f"[bifurcation] {key}")
    top = 100.0 if drive == "U0" else 1e5
    if not (0 < lo < hi <= top):
        raise StudyError(f"[bifurcation] {key} = ({lo:g}, {hi:g}) {unit} is empty or out of range: "
                         f"need 0 < start < stop <= {top:g}")
    at_abs, at_rel = f"at_{drive}", f"at_{drive}_ratio"
    if at_abs in spec and at_rel in spec:
        raise StudyError(f"[bifurcation]: give {at_abs} or {at_rel}, not both")
    if at_abs in spec:
        a = spec[at_abs]
        if not isinstance(a, Mapping) or not {"value", "unit"} <= set(a):
            raise StudyError(f'[bifurcation] {at_abs}: give {{value = ..., unit = "{unit}"}}')
        at, rel = to_si(a["value"], a["unit"], unit, f"[bifurcation] {at_abs}"), False
    else:
        at, rel = spec.get(at_rel, 1.2), True
    if isinstance(at, bool) or not isinstance(at, (int, float)) or not (0 < at <= top):
        raise StudyError(f"[bifurcation] {at_rel if rel else at_abs} = {at!r} is out of range: must be > 0")
    n = spec.get("max_orbits", 60)
    if isinstance(n, bool) or not isinstance(n, int) or not 3 <= n <= 1000:
        raise StudyError(f"[bifurcation] max_orbits = {n!r} is out of range: must be a whole number in [3, 1000]")
    fast = spec.get("fast", True)
    if not isinstance(fast, bool):
        raise StudyError(f"[bifurcation] fast = {fast!r} is not allowed: must be true or false")
    return BifurcationSpec((float(lo), float(hi)), float(at), rel, n, fast, drive)


def bifurcation_point(model, spec: BifurcationSpec, threshold=None) -> dict[str, Any]:
    """The ``[bifurcation]`` values at one point; ``threshold`` a ThresholdResult (found over
    the spec's range if None).  Never raises for a failed computation: flags it."""
    from ..solvers.continuation import branch_from_hopf, hopf_drive
    from ..solvers.orbits import OrbitError, OrbitProblem
    from ..physics.params import ParameterError
    from ..solvers.threshold import find_threshold

    out = {k: math.nan for k in spec.variables}
    out.update(bifurcation_status="ok", bifurcation_message="")
    d = spec.drive
    try:
        if threshold is not None:
            th = threshold
        elif d == "P_lung":
            th = find_threshold(model, P_lung_range=spec.U0_range, criticality="none")
        else:
            th = find_threshold(model, U0_range=spec.U0_range, criticality="none")
        if th.status != "ok" or th.kind != "flutter":
            out.update(bifurcation_status="none" if th.status == "none" else "failed",
                       bifurcation_message=f"no Hopf point: {th.message or th.kind}")
            return out
        prob = OrbitProblem(model, param=d)
        crit = hopf_drive(prob, th)
        at = spec.at * crit if spec.relative else spec.at
        br = branch_from_hopf(prob, th, spec.U0_range[0], spec.U0_range[1], max_points=spec.max_orbits,
                              **(FAST if spec.fast else {}), stop_after_fold_at=at if spec.fast else None)
        folds = [p for p in br.special if p["kind"] == "fold"]
        if br.corner or folds:
            out[f"{d}_offset_fold"] = min(o.value for o in br.orbits) if br.corner else folds[0]["value"]
            out["hysteresis_width"] = crit - out[f"{d}_offset_fold"]
        else:
            out["bifurcation_message"] = f"no fold in range ({br.message})"
        orb = _orbit_at(prob, br, folds, at)
        out.update(amplitude_at=orb.measures["amplitude"], F0_at=orb.F0, stable_at=float(orb.stable))
    except (OrbitError, ParameterError, FloatingPointError, ValueError, RuntimeError) as exc:
        out.update(bifurcation_status="failed", bifurcation_message=str(exc).splitlines()[0])
    return out


def _orbit_at(prob, br, folds, value: float):
    """The orbit at the drive ``value``: shot from the nearest orbit (stable, where there are) of
    the branch beyond its smooth fold (or of a branch without fold) if the branch reaches within
    5 % of it, else from a settled run."""
    from ..solvers.orbits import OrbitError, orbit_from_run, shoot

    rising = all(b.value > a.value for a, b in zip(br.orbits, br.orbits[1:]))   # never turned
    upper = br.orbits[folds[0]["index"] + 1:] if folds and not br.corner else \
        (br.orbits[1:] if rising and not br.corner else [])
    upper = [o for o in upper if o.stable] or upper   # where orbits coexist, the one a run would find
    if upper:
        near = min(upper, key=lambda o: abs(o.value - value))
        if abs(near.value / value - 1) < 0.05:
            # march along the upper branch in steps of at most 0.5 %: one shot from an orbit just
            # beyond the fold may land on the lower (unstable) branch, whose amplitude lies below
            # the fold's
            a_fold = folds[0]["amplitude"] if folds and not br.corner else -math.inf
            n = max(1, math.ceil(abs(value / near.value - 1) / 0.005))
            orb = near
            try:
                for k in range(1, n + 1):
                    orb = shoot(prob, orb.y0, orb.period, near.value + (value - near.value) * k / n)
                    if orb.measures["amplitude"] < a_fold:
                        raise OrbitError("left the upper branch")
                return orb
            except OrbitError:
                pass
    return orbit_from_run(prob, value)
