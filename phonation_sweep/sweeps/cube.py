"""The cube's variables: what a chunk returns, integer flags, the message table, the Dataset.

A sweep point yields floats (``U0_crit`` ...), categorical strings (``status``, ``kind``,
``criticality``; per run ``run_status``, ``run_state``) and a free-text message.  In the cube the
categorical strings are CF flag variables: ``int8`` codes with ``flag_values`` and
``flag_meanings`` (one word per value); :func:`phonation_sweep.io.output.decode_cube` turns them back
into strings.  Messages are kept only where there is one (failures, divergence reasons, skipped
runs), in a table indexed from the point:

* ``message`` (dim ``message_row``): the distinct texts;
* ``message_point`` (dim ``message_entry``): flat C-order index of the point over the axes;
* ``message_run`` (dim ``message_entry``): index along the run dimension, or -1 for the point's
  own message;
* ``message_id`` (dim ``message_entry``): row of ``message``.

A threshold cube (criticality "none") costs 3 float64 + 3 int8 = 27 bytes per point plus the
table and the header.
"""
from __future__ import annotations

from typing import Any, Iterable, Mapping

import numpy as np
import xarray as xr

#: (units, long_name) of the per-point threshold variables
THRESHOLD_VARS = {
    "U0_crit": ("m/s", "critical reference flow velocity (U0 at U0_reference; phonation threshold)"),
    "f_crit": ("Hz", "frequency of the critical mode at threshold"),
    "P_sub_crit": ("Pa", "subglottal pressure at threshold"),
}
#: extra per-point variables of each criticality method
CRITICALITY_VARS = {
    "none": {},
    "lyapunov": {"lyapunov": ("1/s", "first Lyapunov coefficient in gap-scaled coordinates "
                                     "(< 0 supercritical, > 0 subcritical)")},
    "ramp": {"U0_onset": ("m/s", "onset velocity of oscillation on a slow upward ramp of U0"),
             "U0_offset": ("m/s", "offset velocity of oscillation on a slow downward ramp of U0")},
}

#: flag vocabularies: value as the solvers return it -> CF flag meaning (one word); code = position
FLAGS: dict[str, tuple[tuple[str, str], ...]] = {
    "status": (("ok", "ok"), ("none", "none"), ("failed", "failed")),
    "kind": (("", "not_available"), ("none", "none"), ("flutter", "flutter"), ("divergence", "divergence")),
    "criticality": (("", "not_available"), ("not computed", "not_computed"), ("none", "none"),
                    ("supercritical", "supercritical"), ("subcritical", "subcritical"),
                    ("unknown", "unknown"), ("n/a (divergence)", "not_applicable_divergence")),
    # out_of_validity last: the codes of cubes written before it existed keep their meaning
    "run_status": (("ok", "ok"), ("none", "none"), ("failed", "failed"), ("skipped", "skipped"),
                   ("out_of_validity", "out_of_validity")),
    "bifurcation_status": (("ok", "ok"), ("none", "none"), ("failed", "failed")),
    "run_state": (("", "not_available"), ("periodic", "periodic"), ("subharmonic", "subharmonic"),
                  ("rest", "rest"), ("unsettled", "unsettled"), ("ramp", "ramp"), ("blew_up", "blew_up"),
                  ("failed", "failed")),
    "run_validity": (("valid", "valid"), ("out_of_validity", "out_of_validity")),
}
FLAG_LONG_NAMES = {
    "status": "status of the point",
    "kind": "kind of instability (flutter, divergence or none)",
    "criticality": "criticality of the onset",
    "run_status": "status of the nonlinear run",
    "run_state": "state of the settled run",
    "bifurcation_status": "status of the branch computation (ok, none: no Hopf point, failed)",
    "run_validity": "validity of the nonlinear run's assumptions (analysis/validity.py)",
}
FLAG_COMMENTS = {
    "status": "ok: threshold found; none: no instability in U0_range; failed: see message",
    "run_status": "ok: the run completed inside every validity check; out_of_validity: it completed (its "
                  "numbers are kept) but a validity check failed, the reasons are in the message table (never "
                  "counted ok); skipped: outside [nonlinear] where; failed and none: see message",
    "run_validity": "out_of_validity: a validity check failed (contact, boundedness, flow), the reasons are in "
                    "the message table, and run_status then says out_of_validity too; valid: no check failed (also for runs "
                    "not made, see run_status)",
}
_CODES = {name: {v: i for i, (v, _) in enumerate(vocab)} for name, vocab in FLAGS.items()}
#: the code of a point not written yet (the store's fill value; never in a finished cube)
UNSET = -1


def encode_flag(name: str, value: str) -> int:
    """The int8 code of ``value`` of flag variable ``name``; ValueError naming an unknown value."""
    try:
        return _CODES[name][value]
    except KeyError:
        allowed = ", ".join(repr(v) for v, _ in FLAGS[name])
        raise ValueError(f"{name} = {value!r} is not a known value: must be one of {allowed}") from None


def flag_word(name: str, value: str) -> str:
    """The CF flag meaning of ``value`` (what :func:`output.decode_cube` gives back)."""
    return FLAGS[name][encode_flag(name, value)][1]


def flag_attrs(name: str) -> dict[str, Any]:
    vocab = FLAGS[name]
    attrs = {"long_name": FLAG_LONG_NAMES[name],
             "flag_values": np.arange(len(vocab), dtype=np.int8),
             "flag_meanings": " ".join(w for _, w in vocab)}
    if name in FLAG_COMMENTS:
        attrs["comment"] = FLAG_COMMENTS[name]
    return attrs


class Layout:
    """Names of a study's per-point and per-run variables, split into floats and flags."""

    def __init__(self, study):
        self.point_floats: list[str] = []
        self.point_flags: list[str] = ["status"]
        self.run_floats: list[str] = []
        self.run_flags: list[str] = []
        self.n_runs = 0
        if study.threshold is not None:
            self.point_floats += list(THRESHOLD_VARS) + list(CRITICALITY_VARS[study.threshold.criticality])
            from .sensitivity_columns import sensitivity_output
            prefix = sensitivity_output(study.base)
            self.point_floats += [f"{prefix}_d{n}" for n in getattr(study.threshold, "sensitivities", ())]
            self.point_flags += ["kind", "criticality"]
        if study.nonlinear is not None:
            self.run_floats += ["U0_run", *study.nonlinear.measures]
            self.run_flags += ["run_status", "run_state", "run_validity"]
            self.n_runs = len(study.nonlinear.run_values)
        if getattr(study, "bifurcation", None) is not None:
            self.point_floats += list(study.bifurcation.variables)
            self.point_flags += ["bifurcation_status"]

    @property
    def point_vars(self) -> list[str]:
        return self.point_floats + self.point_flags

    @property
    def run_vars(self) -> list[str]:
        return self.run_floats + self.run_flags

    @property
    def all_vars(self) -> list[str]:
        return self.point_vars + self.run_vars

    def is_flag(self, name: str) -> bool:
        return name in self.point_flags or name in self.run_flags

    def empty(self, n: int) -> dict[str, np.ndarray]:
        """Arrays for ``n`` points, all unset (NaN floats, UNSET flags)."""
        out: dict[str, np.ndarray] = {}
        for v in self.point_floats:
            out[v] = np.full(n, np.nan)
        for v in self.point_flags:
            out[v] = np.full(n, UNSET, dtype=np.int8)
        for v in self.run_floats:
            out[v] = np.full((n, self.n_runs), np.nan)
        for v in self.run_flags:
            out[v] = np.full((n, self.n_runs), UNSET, dtype=np.int8)
        return out


class MessageTableBuilder:
    """The message table built chunk by chunk (:meth:`add` in the order of the chunks' points):
    each chunk's entries are kept as int32 arrays at once, so the memory is 12 bytes per entry
    plus the distinct texts, not a Python object per entry."""

    def __init__(self):
        self.texts: dict[str, int] = {}
        self.parts: list[np.ndarray] = []

    def add(self, start: int, messages: Iterable[tuple[int, int, str]]) -> None:
        """Entries ``(local point index, run index or -1, text)`` of a chunk starting at flat point
        ``start`` (after every chunk of lower points)."""
        ms = sorted(messages, key=lambda e: (e[0], e[1]))
        if ms:
            rows = [(start + int(i), int(j), self.texts.setdefault(str(t), len(self.texts))) for i, j, t in ms]
            self.parts.append(np.array(rows, dtype=np.int32).reshape(-1, 3))

    def table(self) -> dict[str, np.ndarray]:
        a = np.concatenate(self.parts) if self.parts else np.empty((0, 3), dtype=np.int32)
        return {"message": np.array(list(self.texts), dtype=object),
                "message_point": np.ascontiguousarray(a[:, 0]),   # CF 1.8: no int64
                "message_run": np.ascontiguousarray(a[:, 1]),
                "message_id": np.ascontiguousarray(a[:, 2])}


def message_table(entries: Iterable[tuple[int, int, str]]) -> dict[str, np.ndarray]:
    """The message table of ``(flat point index, run index or -1, text)`` entries, sorted by point
    and run, texts deduplicated in order of first appearance."""
    b = MessageTableBuilder()
    b.add(0, entries)
    return b.table()


def variable_attrs(study) -> dict[str, dict[str, Any]]:
    """Attributes (units, long_name, flags) of every variable and coordinate of the cube."""
    lay = Layout(study)
    out: dict[str, dict[str, Any]] = {
        a.name: {"units": a.unit, "long_name": a.long_name, "spacing": a.spacing, "given_unit": a.given_unit}
        for a in study.axes}
    floats = {**{v: {"units": u, "long_name": ln} for v, (u, ln) in THRESHOLD_VARS.items()},
              **{v: {"units": u, "long_name": ln} for c in CRITICALITY_VARS.values() for v, (u, ln) in c.items()}}
    if getattr(study, "bifurcation", None) is not None:
        floats.update({v: {"units": u, "long_name": ln} for v, (u, ln) in study.bifurcation.variables.items()})
    if study.threshold is not None and getattr(study.threshold, "sensitivities", ()):
        from .sensitivity_columns import sensitivity_attrs, sensitivity_output
        prefix = sensitivity_output(study.base)
        floats.update(sensitivity_attrs(study.threshold.sensitivities, prefix,
                                        getattr(study.base, "UNITS", None) if prefix == "dP_sub_crit" else None))
    nl = study.nonlinear
    if nl is not None:
        from .study import measure_units

        by_pressure = getattr(nl, "drive", "U0") == "P_lung"
        out[nl.run_dim] = {"units": "1" if nl.relative else ("Pa" if by_pressure else "m/s"),
                           "long_name": ("lung pressure over its threshold value" if nl.relative
                                         else "lung pressure of the nonlinear run") if by_pressure
                           else "reference flow velocity U0 over its threshold value" if nl.relative
                           else "reference flow velocity of the nonlinear run (U0 at U0_reference)"}
        units, long_names = measure_units() or {}, _measure_long_names()
        floats["U0_run"] = {"units": "m/s", "long_name": "reference flow velocity of the nonlinear run (U0 at "
                            "U0_reference)"
                            + (" (time mean over its settled cycles)" if by_pressure else "")}
        for m in nl.measures:
            floats[m] = {"units": units.get(m) or "1", "long_name": long_names.get(m, f"vibration measure {m}")}
            if not units.get(m, "x"):  # a flag stored as 0.0 / 1.0
                floats[m].update(flag_values=np.array([0.0, 1.0]), flag_meanings="false true")
    for v in lay.all_vars:
        out[v] = flag_attrs(v) if lay.is_flag(v) else floats[v]
    flat_doc = f"flat C-order index of the point over ({', '.join(study.dims)})"
    out["message"] = {"long_name": "distinct messages (reasons for a status)"}
    out["message_point"] = {"long_name": "point of the message", "comment": flat_doc}
    out["message_run"] = {"long_name": "run of the message (-1: the point's own message)",
                          "comment": "index along the run dimension" if nl is not None else "always -1"}
    out["message_id"] = {"long_name": "index of the message text in variable message"}
    return out


def build_cube(study, data: Mapping[str, np.ndarray], messages: Mapping[str, np.ndarray],
               attrs: Mapping[str, Any]) -> xr.Dataset:
    """The cube Dataset from flat arrays ``data`` (layout of :class:`Layout`), the message table
    and global attributes.  Raises ValueError if a point was never filled."""
    lay = Layout(study)
    unfilled = np.flatnonzero(np.asarray(data["status"]) == UNSET)
    if unfilled.size:
        raise ValueError(f"{unfilled.size} of {study.n_points} points were never filled "
                         f"(first flat index {int(unfilled[0])}); the cube is not written")
    shape, dims = study.shape, study.dims
    va = variable_attrs(study)
    coords = {a.name: (a.name, np.asarray(a.values), va[a.name]) for a in study.axes}
    dvars: dict[str, Any] = {v: (dims, np.asarray(data[v]).reshape(shape), va[v]) for v in lay.point_vars}
    nl = study.nonlinear
    if nl is not None:
        rdim = nl.run_dim
        coords[rdim] = (rdim, np.asarray(nl.run_values), va[rdim])
        for v in lay.run_vars:
            dvars[v] = (dims + (rdim,), np.asarray(data[v]).reshape(shape + (lay.n_runs,)), va[v])
    dvars["message"] = ("message_row", messages["message"].astype(str), va["message"])
    for v in ("message_point", "message_run", "message_id"):
        dvars[v] = ("message_entry", messages[v], va[v])
    ds = xr.Dataset(dvars, coords=coords, attrs=dict(attrs))
    for c in ds.coords:
        ds[c].encoding["_FillValue"] = None  # CF: coordinates have no missing values
    for v in ds.data_vars:
        if ds[v].dtype.kind in "iu":
            ds[v].encoding["_FillValue"] = None
    return ds


def _measure_long_names() -> dict[str, str]:
    try:
        from ..analysis.measures import MEASURE_LONG_NAMES
    except ImportError:
        return {}
    return dict(MEASURE_LONG_NAMES)
