"""Fixes of a new user's trial on main: U0's wording, tracebacks, labels and small frictions."""
from __future__ import annotations

import pytest

from phonation_sweep.cli import main


# --- U0 is the reference flow velocity at U0_reference, not the velocity at the inlet -------------
def test_U0_help_says_what_U0_is(capsys):
    with pytest.raises(SystemExit):
        main(["simulate", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "reference flow velocity U0" in text and "U0_reference" in text
    assert "inlet flow velocity" not in text


def test_run_file_U0_names_the_flow_factor(tmp_path):
    from phonation_sweep.physics.model import Model
    from phonation_sweep.physics.presets import get_preset
    from phonation_sweep.solvers.simulate import simulate

    p = get_preset("sidlof2005")
    ds = simulate(p, 2.8, 0.002)
    ln = ds["U0"].attrs["long_name"]
    assert "reference flow velocity" in ln and p.fluid.U0_reference in ln
    assert f"{Model.from_params(p).flow_factor * 1e3:.4g} mm" in ln


def test_cube_U0_long_names_are_not_inlet_velocity():
    from phonation_sweep.sweeps.cube import variable_attrs
    from phonation_sweep.sweeps.study import parse_study

    study = parse_study({"preset": "sidlof2005", "axes": {"eta": {"values": [1.4, 1.6], "unit": "1"}},
                         "threshold": {}, "nonlinear": {"U0_ratio": [1.2], "duration": {"value": 0.1, "unit": "s"},
                                                        "measures": ["F0"]}})
    attrs = variable_attrs(study)
    for v in ("U0_crit", "U0_run"):
        assert "reference flow velocity" in attrs[v]["long_name"] and "U0_reference" in attrs[v]["long_name"]


# --- a run too short or too wild for a whole cycle ---------------------------------------------
def test_cycle_starts_without_a_dip_is_empty_not_an_error():
    import numpy as np

    from phonation_sweep.analysis.measures import cycle_starts

    t = np.linspace(0.0, 0.01, 200)
    x = np.linspace(-1.0, 1.0, 200)          # one upward crossing, never below -hysteresis
    assert cycle_starts(t, x, hysteresis=2.0).size == 0


def test_animation_of_a_run_without_a_whole_cycle(tmp_path):
    """A blown-up run (no whole cycle) animates its last 10 ms instead of raising deep inside."""
    import numpy as np

    from phonation_sweep.figures.plots import _animation_times

    import xarray as xr
    t = np.linspace(0.0, 0.004, 200)
    # starts just below the tail's mid-range, rises, then runs away downwards: one upward crossing
    # that follows no dip (so no cycle start), as in a run that blows up within its first cycle
    gap = 1e-4 * np.interp(t, [0.0, 0.002, 0.004], [0.49, 1.0, 0.0])
    ds = xr.Dataset({"gap": ("time", gap)}, coords={"time": t})
    times = _animation_times(ds, 12)
    assert len(times) == 12 and times[0] >= t[0] and times[-1] < t[-1]
