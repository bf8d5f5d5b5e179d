"""[threshold] sensitivities in studies (cube variables, CF units), the dominant-parameter map and the
sensitivity figures."""
import numpy as np
import pytest
import xarray as xr

from phonation_sweep.cli import main
from phonation_sweep.figures.sensitivity_plots import dominant_parameter, screening_figure, tornado_figure
from phonation_sweep.solvers.threshold import find_threshold
from phonation_sweep.sweeps.study import StudyError, parse_study
from phonation_sweep.sweeps.sweep import run_sweep

RAW = {"title": "sens", "axes": {"eta": {"values": [1.2, 2.0, 3.0], "unit": "1"},
                                 "gap": {"values": [0.2, 0.3], "unit": "mm"}},
       "threshold": {"sensitivities": ["eta", "gap", "f2", "V_sub"]}}


@pytest.fixture(scope="module")
def cube(tmp_path_factory):
    out = tmp_path_factory.mktemp("sens") / "c.nc"
    run_sweep(parse_study(RAW), out, serial=True, progress=False)
    return out


def test_cube_variables_match_find_threshold_and_carry_cf_units(cube):
    with xr.open_dataset(cube) as ds:
        assert ds.dU0_crit_dgap.attrs["units"] == "m s-1/m" and ds.dU0_crit_deta.attrs["units"] == "m s-1"
        assert ds.dU0_crit_df2.attrs["units"] == "m s-1/Hz" and "long_name" in ds.dU0_crit_df2.attrs
        assert np.all(np.isnan(ds.dU0_crit_dV_sub.values))          # does not act with the flow inlet
        p = parse_study(RAW).params_at({"eta": 2.0, "gap": 0.3e-3})
        ref = find_threshold(p, criticality="none", sensitivities=["gap"]).extra["sensitivities"]["gap"]
        assert float(ds.dU0_crit_dgap.sel(eta=2.0, gap=0.3e-3)) == pytest.approx(ref["dU0_crit"], rel=1e-9)


def test_dominant_parameter_is_the_largest_change_over_the_range(cube):
    with xr.open_dataset(cube) as ds:
        dom = dominant_parameter(ds.load())
        span = {"eta": 1.8, "gap": 0.1e-3}
        for i in range(3):
            for j in range(2):
                c = {n: abs(float(ds[f"dU0_crit_d{n}"][i, j])) * span[n] for n in span}
                c["f2"] = abs(float(ds.dU0_crit_df2[i, j])) * 0.1 * 180.0     # not an axis: 10 % of its value
                assert dom.values[i, j] == max(c, key=c.get)


def test_dominant_parameter_map_cli(cube, tmp_path):
    out = tmp_path / "dom.png"
    assert main(["plot", "map", str(cube), "--var", "dominant_parameter", "--out", str(out)]) == 0
    assert out.stat().st_size > 0


def test_dominant_parameter_needs_sensitivities(tmp_path, capsys):
    out = tmp_path / "plain.nc"
    run_sweep(parse_study({**RAW, "threshold": {}}), out, serial=True, progress=False)
    assert main(["plot", "map", str(out), "--var", "dominant_parameter"]) == 2
    assert "no dU0_crit_d<name> variables" in capsys.readouterr().err


def test_bad_sensitivity_names_in_a_study():
    with pytest.raises(StudyError, match="'shape' is not allowed"):
        parse_study({**RAW, "threshold": {"sensitivities": ["shape"]}})


def test_figures_have_labelled_axes():
    sens = find_threshold(parse_study(RAW).base, criticality="none", sensitivities=["eta", "gap", "f1"]).extra["sensitivities"]
    ax = tornado_figure(sens).axes[0]
    assert "elasticity" in ax.get_xlabel() and ax.get_ylabel()
    ds = xr.Dataset({k: (("output", "parameter"), np.ones((1, 2))) for k in ("mu_star", "mu_star_conf", "mu", "sigma")},
                    coords={"output": ["U0_crit"], "parameter": ["eta", "gap"]})
    ds["output_units"] = ("output", ["m/s"])
    ds.attrs.update(method="morris", n_evaluations=6, conf_level=0.95)
    axes = screening_figure(ds).axes
    assert "[m/s]" in axes[0].get_ylabel() and axes[-1].get_xlabel() == "parameter"


def test_sweep_point_with_sensitivities_computes_no_mode_description():
    """A sweep point asks find_threshold(..., mode=False) (the cube stores no critical mode): with
    sensitivities too, the search leaves the mode description out (a quarter of a search's cost
    at the preset), and the point's threshold and derivatives are those of find_threshold."""
    from phonation_sweep.sweeps.sweep import evaluate_point
    study = parse_study(RAW)
    values = {"eta": 2.0, "gap": 0.3e-3}
    out = evaluate_point(study, values)
    assert set(out["extra"]) == {"sensitivities"}
    ref = find_threshold(study.params_at(values), **study.threshold.kwargs())
    assert "amplitude_ratio_w2_w1" in ref.extra               # what the point leaves out
    assert out["U0_crit"] == ref.U0_crit
    for name in ("eta", "gap", "f2"):
        assert out[f"dU0_crit_d{name}"] == ref.extra["sensitivities"][name]["dU0_crit"]


@pytest.mark.parametrize("inlet", ["flow", "cavity"])
def test_result_dict_is_the_dataclass_copy(inlet):
    """ThresholdResult.to_dict copies ``extra`` (mode description, sensitivities, y_eq) as
    dataclasses.asdict does, without asdict's cost: equal dicts, no object shared with the result."""
    from dataclasses import asdict
    from phonation_sweep.physics.presets import get_preset
    r = find_threshold(get_preset("sidlof2005").with_overrides({"inlet": inlet}), criticality="none",
                       sensitivities=["eta", "gap"])
    ref = {**asdict(r), "U0_range": list(r.U0_range), "P_lung_range": list(r.P_lung_range), "V_eq": list(r.V_eq)}
    got = r.to_dict()
    assert got.keys() == ref.keys() and len(got["extra"]) > 1
    for key in got:
        np.testing.assert_equal(got[key], ref[key], err_msg=key)
    assert got["extra"]["sensitivities"]["eta"] is not r.extra["sensitivities"]["eta"]
