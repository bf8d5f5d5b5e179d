"""The [bifurcation] study section: parsing, per-point values, failures flagged."""
import math

import pytest
import xarray as xr

from phonation_sweep.io.output import decode_cube

from phonation_sweep.sweeps.bifurcation_study import bifurcation_point, parse_bifurcation
from phonation_sweep.physics.model import Model
from phonation_sweep.sweeps.study import parse_study
from phonation_sweep.sweeps.units import StudyError
from phonation_sweep.sweeps.sweep import run_sweep


@pytest.mark.parametrize("spec,frag", [({"U0_range": {"start": 2, "stop": 1, "unit": "m/s"}}, "empty"),
                                       ({"bogus": 1}, "bogus"), ({"max_orbits": 1}, "max_orbits"),
                                       ({"at_U0_ratio": 1.2, "at_U0": {"value": 2, "unit": "m/s"}}, "not both")])
def test_bad_section(spec, frag):
    with pytest.raises(StudyError, match=frag):
        parse_bifurcation(spec)


def test_no_hopf_point_is_flagged(model):
    out = bifurcation_point(model, parse_bifurcation({"U0_range": {"start": 0.3, "stop": 1.0, "unit": "m/s"}}))
    assert out["bifurcation_status"] == "none" and "no Hopf point" in out["bifurcation_message"]
    assert math.isnan(out["U0_offset_fold"])


@pytest.mark.slow
def test_sweep_point_equals_direct_call(tmp_path, preset):
    raw = {"preset": "sidlof2005", "axes": {"g_closure": {"values": [0.04], "unit": "mm"}},
           "threshold": {"U0_range": {"start": 0.3, "stop": 3.0, "unit": "m/s"}},
           "bifurcation": {"at_U0": {"value": 2.8, "unit": "m/s"}, "max_orbits": 40}}
    study = parse_study(raw, name="t")
    cube = decode_cube(xr.load_dataset(run_sweep(study, tmp_path / "c.nc", serial=True, progress=False)))
    direct = bifurcation_point(Model.from_params(preset.with_overrides({"g_closure": 0.04e-3})),
                               study.bifurcation)
    assert str(cube.bifurcation_status.values.ravel()[0]) == "ok"
    for v in ("U0_offset_fold", "hysteresis_width", "amplitude_at", "F0_at"):
        assert float(cube[v].values.ravel()[0]) == pytest.approx(direct[v], rel=1e-9)
        assert "units" in cube[v].attrs
    assert direct["hysteresis_width"] > 0 and direct["amplitude_at"] > 0


def test_drive_keys_follow_the_inlet():
    """The pressure inlet continues in P_lung: U0 keys are refused there (and P_lung keys with
    the other inlets), and the per-point variables are named and unit-ed by the drive."""
    with pytest.raises(StudyError, match="P_lung"):
        parse_bifurcation({"U0_range": {"start": 0.3, "stop": 3.0, "unit": "m/s"}}, inlet="pressure")
    with pytest.raises(StudyError, match="U0"):
        parse_bifurcation({"at_P_lung_ratio": 1.1}, inlet="cavity")
    with pytest.raises(StudyError, match="P_lung_range"):
        parse_bifurcation({"P_lung_range": {"start": 900, "stop": 100, "unit": "Pa"}}, inlet="pressure")
    spec = parse_bifurcation({"P_lung_range": {"start": 0.1, "stop": 3.0, "unit": "kPa"}}, inlet="pressure")
    assert spec.drive == "P_lung" and spec.U0_range == (100.0, 3000.0)
    assert spec.variables["P_lung_offset_fold"][0] == "Pa" and spec.variables["hysteresis_width"][0] == "Pa"


@pytest.mark.slow
def test_pressure_inlet_study_in_P_lung(tmp_path):
    """A [bifurcation] study with the pressure inlet: the branch is continued in P_lung, the cube
    carries P_lung_offset_fold and hysteresis_width in Pa, and the orbit at 1.1 P_lung_crit (shot
    from the branch) equals the orbit of a settled run there (a second method) within 0.5 %.
    This configuration is supercritical (l1 < 0): no fold, flagged in the message."""
    from phonation_sweep.solvers.orbits import OrbitProblem, orbit_from_run

    raw = {"preset": "sidlof2005", "fixed": {"inlet": "pressure", "L_supra": {"value": 2000.0, "unit": "kg/m^4"}},
           "axes": {"gap": {"values": [0.25], "unit": "mm"}},
           "threshold": {"U0_range": {"start": 0.3, "stop": 3.0, "unit": "m/s"}},
           "bifurcation": {"P_lung_range": {"start": 10, "stop": 3000, "unit": "Pa"},
                           "at_P_lung_ratio": 1.1, "max_orbits": 15}}
    study = parse_study(raw, name="p")
    cube = decode_cube(xr.load_dataset(run_sweep(study, tmp_path / "p.nc", serial=True, progress=False)))
    assert "U0_offset_fold" not in cube
    assert cube.P_lung_offset_fold.attrs["units"] == "Pa" and cube.hysteresis_width.attrs["units"] == "Pa"
    assert str(cube.bifurcation_status.values.ravel()[0]) == "ok"
    assert math.isnan(float(cube.P_lung_offset_fold.values.ravel()[0]))   # supercritical: no fold
    from phonation_sweep.solvers.threshold import find_threshold

    model = Model.from_params(study.params_at(study.point(0)))
    Pc = find_threshold(model, P_lung_range=(10.0, 3000.0), criticality="none").P_lung_crit
    run = orbit_from_run(OrbitProblem(model, param="P_lung"), 1.1 * Pc)
    assert float(cube.F0_at.values.ravel()[0]) == pytest.approx(run.F0, rel=5e-3)
    assert float(cube.amplitude_at.values.ravel()[0]) == pytest.approx(run.measures["amplitude"], rel=5e-3)
    assert float(cube.stable_at.values.ravel()[0]) == float(run.stable) == 1.0
