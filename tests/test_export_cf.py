"""export --csv (a tidy table) and the CF checker on single runs."""
from __future__ import annotations

import csv
import json

import numpy as np
import pytest
import xarray as xr

from phonation_sweep.io.output import decode_cube

from phonation_sweep.cli import main
from phonation_sweep.io.output import open_run, write_netcdf_atomic, write_run_atomic
from phonation_sweep.solvers.simulate import simulate
from phonation_sweep.sweeps.study import parse_study
from phonation_sweep.sweeps.sweep import run_sweep


def _point(study, v):
    return {"status": "ok" if v["eta"] < 3 else "failed", "message": "" if v["eta"] < 3 else "synthetic, with, commas",
            "U0_crit": v["eta"] * v["gap"] * 1e3 if v["eta"] < 3 else np.nan, "f_crit": 150.0,
            "kind": "flutter", "criticality": "none", "P_sub_crit": 400.0}


def test_export_csv_one_row_per_point_units_in_header(tmp_path, capsys):
    study = parse_study({"title": "export", "axes": {"eta": {"values": [1.5, 2.0, 3.5], "unit": "1"},
                                                     "gap": {"values": [0.2, 0.3], "unit": "mm"}},
                         "threshold": {"criticality": "none"}}, name="export")
    cube = run_sweep(study, tmp_path / "e.nc", serial=True, point_fn=_point, progress=False)
    out = tmp_path / "e.csv"
    assert main(["export", str(cube), "--csv", str(out)]) == 0
    assert "6 rows" in capsys.readouterr().out
    with open(out, newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 6
    header = list(rows[0])
    assert header[:2] == ["eta [1]", "gap [m]"] and "U0_crit [m/s]" in header and "f_crit [Hz]" in header
    assert "status" in header and "kind" in header
    with xr.open_dataset(cube) as raw:
        ds = decode_cube(raw)
        for r in rows:
            eta, gap = float(r["eta [1]"]), float(r["gap [m]"])
            want = float(ds.U0_crit.sel(eta=eta, gap=gap))
            got = r["U0_crit [m/s]"]
            assert (got == "" and np.isnan(want)) or float(got) == pytest.approx(want, rel=1e-9)
            assert r["status"] == str(ds.status.sel(eta=eta, gap=gap).values)
    assert {r["message"] for r in rows if r["status"] == "failed"} == {"synthetic, with, commas"}


@pytest.fixture(scope="module")
def run_ds(preset):
    return simulate(preset, 2.8, 0.01)


@pytest.fixture(scope="module")
def run_file(tmp_path_factory, run_ds):
    return write_run_atomic(run_ds, tmp_path_factory.mktemp("cf") / "run.nc")


def test_single_run_time_is_a_coordinate_in_seconds_without_fill_value(run_file):
    import netCDF4

    with netCDF4.Dataset(run_file) as nc:
        t = nc.variables["time"]
        assert "_FillValue" not in t.ncattrs()
        assert t.dimensions == ("sample",) and t.units == "s" and "since" not in t.units
        assert "standard_name" not in t.ncattrs() and "axis" not in t.ncattrs()   # a duration, not a date
        assert "time" in nc.variables["w1"].coordinates.split()


def test_plain_xarray_reads_the_run_time_as_float_seconds(run_file, run_ds):
    with xr.open_dataset(run_file) as ds:
        assert ds.time.dtype == np.float64 and ds.time.attrs["units"] == "s"
        np.testing.assert_array_equal(ds.time.values, run_ds.time.values)
        np.testing.assert_array_equal(ds.w1.values, run_ds.w1.values)
        back = ds.swap_dims(sample="time")     # the documented one-liner gives simulate's layout
        assert back.sel(time=slice(0.005, None)).sizes["time"] == int((run_ds.time >= 0.005).sum())


def test_open_run_gives_back_the_in_memory_layout(run_file, run_ds, tmp_path):
    back = open_run(run_file)
    assert list(back.indexes) == ["time"] and back.w1.dims == ("time",)
    xr.testing.assert_identical(back.drop_attrs(), run_ds.drop_attrs())
    old = write_netcdf_atomic(run_ds, tmp_path / "old.nc")      # a file of the former layout still reads
    xr.testing.assert_identical(open_run(old).drop_attrs(), run_ds.drop_attrs())


def _cf_high_priority(path, tmp_path) -> list[str]:
    from compliance_checker.runner import CheckSuite, ComplianceChecker

    CheckSuite().load_all_available_checkers()
    report = tmp_path / "cf.json"
    ComplianceChecker.run_checker(str(path), ["cf:1.8"], 0, "normal", output_filename=str(report),
                                  output_format="json")
    res = json.loads(report.read_text())["cf:1.8"]
    return [m for r in res["high_priorities"] for m in r["msgs"]]


def test_cf_checker_has_no_high_priority_failures_on_a_run(run_file, tmp_path):
    assert _cf_high_priority(run_file, tmp_path) == []


@pytest.mark.parametrize("attrs, expect", [
    ({"units": "s", "standard_name": "time", "axis": "T"}, "since"),   # the layout before: a 'time' dimension
    ({"units": "s", "long_name": "time"}, "standard_name='time'"),      # ... without the date it lacks
])
def test_cf_checker_fails_a_time_dimension_in_plain_seconds(run_ds, tmp_path, attrs, expect):
    """The check above can fail: a run whose dimension is 'time' in plain seconds is refused."""
    ds = run_ds.copy()
    ds["time"].attrs = attrs
    msgs = _cf_high_priority(write_netcdf_atomic(ds, tmp_path / "old.nc"), tmp_path)
    assert any(expect in m for m in msgs), msgs


def test_cf_checker_passes_a_sweep_cube(tmp_path):
    study = parse_study({"title": "cf cube", "axes": {"eta": {"values": [1.5, 2.0], "unit": "1"}},
                         "threshold": {"criticality": "none"}}, name="cfcube")
    cube = run_sweep(study, tmp_path / "c.nc", serial=True, point_fn=_point, progress=False)
    assert _cf_high_priority(cube, tmp_path) == []


def test_readme_figures_exist_and_come_from_the_script():
    import re
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    readme = (root / "README.md").read_text()
    images = re.findall(r"!\[[^\]]*\]\(([^)]+\.png)\)", readme)
    script = (root / "scripts" / "docs_figures.py").read_text()
    assert len(images) >= 2
    for img in images:
        assert (root / img).is_file(), img
        assert Path(img).name in script, f"{img} is not written by scripts/docs_figures.py"
