"""``[threshold] sensitivities = [...]``: the local sensitivities of a study's thresholds as cube
variables ``dU0_crit_d<name>`` (the seed's model) or ``dP_sub_crit_d<name>`` (a model family's,
whose threshold is P_sub,crit): parsing, the values of a point, their CF attributes."""
from __future__ import annotations

import math
from typing import Any, Mapping

from ..physics.families import is_family
from ..physics.params import PARAM_UNITS, ParameterError

#: the derivative each kind of model's cube carries, with its CF unit
OUTPUTS = {"dU0_crit": "m s-1", "dP_sub_crit": "Pa"}


def sensitivity_output(base) -> str:
    """``dU0_crit`` for the seed's parameters, ``dP_sub_crit`` for a model family's."""
    return "dU0_crit" if not is_family(base) else "dP_sub_crit"


def sensitivity_variables(names: list[str]) -> dict[str, str]:
    """``{variable: parameter}`` of the names (of a cube's variables) that are sensitivities."""
    out = {}
    for v in names:
        for prefix in OUTPUTS:
            if str(v).startswith(prefix + "_d"):
                out[str(v)] = str(v)[len(prefix) + 2:]
    return out


def parse_threshold_sensitivities(names, base=None) -> tuple[str, ...]:
    """The names of ``[threshold] sensitivities`` (continuous parameters of ``base``'s model; the
    seed's if None); ParameterError otherwise."""
    if isinstance(names, str) or not isinstance(names, (list, tuple)):
        raise ParameterError(f"[threshold] sensitivities = {names!r}: give a list of parameter names, e.g. [\"eta\", \"gap\"]")
    if sensitivity_output(base) == "dP_sub_crit":
        from ..solvers.family_sensitivity import family_candidates
        allowed = family_candidates(base)
    else:
        from ..solvers.sensitivity_common import CONTINUOUS
        allowed = CONTINUOUS
    bad = [n for n in names if n not in allowed]
    if bad:
        raise ParameterError(f"[threshold] sensitivities: {bad[0]!r} is not allowed: must be one of {', '.join(allowed)}")
    return tuple(dict.fromkeys(names))


def sensitivity_columns(sens: Mapping[str, Any], names, output: str = "dU0_crit") -> dict[str, float]:
    """``<output>_d<name>`` of each name (NaN where there is no threshold or the parameter does not
    act with the inlet, or on a family's threshold)."""
    return {f"{output}_d{n}": float(sens[n][output]) if n in sens else math.nan for n in names}


def _per_unit(unit: str, of: str = "m s-1") -> str:
    """CF (UDUNITS) units of d(output)/dtheta, output in ``of``, for a parameter of SI unit ``unit``."""
    if unit in ("", "1"):
        return of
    u = unit.replace("^-3/2", "-1.5").replace("^", "")
    return f"{of}/({u})" if " " in u or "/" in u else f"{of}/{u}"


def sensitivity_attrs(names, output: str = "dU0_crit", units: Mapping[str, str] | None = None) -> dict[str, dict[str, str]]:
    """CF attributes of the ``<output>_d<name>`` variables; ``units`` the parameters' SI units
    (the seed's ``PARAM_UNITS`` if None)."""
    units = PARAM_UNITS if units is None else units
    what = output[1:]
    return {f"{output}_d{n}": {"units": _per_unit(units.get(n, "1"), OUTPUTS[output]),
                               "long_name": f"derivative of {what} with respect to {n} (implicit differentiation "
                                            "of the critical condition)",
                               "comment": f"per unit of {n} [{units.get(n, '1') or '1'}]"} for n in names}
