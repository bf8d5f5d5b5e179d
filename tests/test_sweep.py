"""The sweep runner: equality with direct calls, a 2-worker cluster, resume, failure isolation."""
from __future__ import annotations

import functools
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from phonation_sweep.cli import main
from phonation_sweep.physics.presets import get_preset
from phonation_sweep.sweeps.study import load_study, parse_study
from phonation_sweep.sweeps.cube import flag_word
from phonation_sweep.io.output import decode_cube
from phonation_sweep.sweeps.sweep import checkpoint_path, missing_chunks, parts_dir, run_sweep

ROOT = Path(__file__).resolve().parents[1]


def cube(path):
    """A cube in memory with its flags and messages as strings."""
    return decode_cube(xr.load_dataset(path))


def threshold_study(eta=(1.5, 2.0, 3.0), gap_mm=(0.2, 0.3), chunk_size=2, extra_axes=None):
    raw = {"title": "test", "chunk_size": chunk_size,
           "axes": {"eta": {"values": list(eta), "unit": "1"},
                    "gap": {"values": list(gap_mm), "unit": "mm"}, **(extra_axes or {})},
           "threshold": {"criticality": "none"}}
    return parse_study(raw, name="t")


# -- point functions for the tests (module level, so worker processes can import them) --------
CALLS: list[dict] = []


def fake_point(study, values):
    """A cheap, deterministic point: U0_crit = eta * gap[mm]; one point fails."""
    CALLS.append(dict(values))
    if values["eta"] == 3.0 and values["gap"] == pytest.approx(0.3e-3):
        raise RuntimeError("synthetic failure at eta=3")
    return {"status": "ok", "message": "", "U0_crit": values["eta"] * values["gap"] * 1e3,
            "f_crit": 100.0 * values["eta"], "kind": "flutter", "criticality": "not computed",
            "P_sub_crit": 1.0}


class Interrupt(BaseException):
    """Stands in for a kill: not an Exception, so the per-point guard does not catch it."""


def interrupting_point(study, values):
    if len(CALLS) == 3:
        raise Interrupt()
    return fake_point(study, values)


def die_once(marker, study, values):
    """Kills its worker process the first time it runs anywhere (marker file), then works."""
    if not os.path.exists(marker):
        Path(marker).write_text("died")
        os._exit(1)
    return fake_point(study, values)


@pytest.fixture(autouse=True)
def _reset_calls():
    CALLS.clear()


@pytest.fixture(scope="module")
def client():
    distributed = pytest.importorskip("distributed")
    from phonation_sweep.sweeps.cluster import local_cluster

    cluster = local_cluster(2)     # the sweep's own: on 127.0.0.1, free ports, no dashboard
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


# -- equality with direct calls -----------------------------------------------------------------
def test_point_equals_direct_find_threshold(tmp_path):
    from phonation_sweep.solvers.threshold import find_threshold

    study = threshold_study(eta=(1.5, 3.0), gap_mm=(0.25, 0.4))
    out = run_sweep(study, tmp_path / "c.nc", serial=True, progress=False)
    lazy = xr.open_dataset(out)
    assert not lazy["U0_crit"].variable._in_memory  # opened lazily
    ds = decode_cube(lazy)
    for eta in ds.eta.values:
        for gap in ds.gap.values:
            direct = find_threshold(get_preset("sidlof2005").with_overrides({"eta": eta, "gap": gap}),
                                    criticality="none").to_dict()
            pt = ds.sel(eta=eta, gap=gap)
            for k in ("U0_crit", "f_crit", "P_sub_crit"):
                assert pt[k].item() == direct[k]  # exactly
            assert pt["kind"].item() == flag_word("kind", direct["kind"])
            assert pt["status"].item() == direct["status"]
    assert ds.gap.attrs["units"] == "m" and ds.U0_crit.attrs["units"] == "m/s"
    assert np.allclose(ds.gap.values, [0.25e-3, 0.4e-3], rtol=0, atol=1e-18)
    lazy.close()


def test_cube_metadata(tmp_path):
    study = threshold_study()
    out = run_sweep(study, tmp_path / "c.nc", serial=True, point_fn=fake_point, progress=False)
    with cube(out) as ds:
        for k in ("Conventions", "title", "source", "history", "references", "study_spec", "study_hash"):
            assert ds.attrs[k], k
        from phonation_sweep import __version__
        import json
        assert "git" in ds.attrs["source"] and __version__ in ds.attrs["source"]
        spec = json.loads(ds.attrs["study_spec"])
        assert [a["name"] for a in spec["axes"]] == ["eta", "gap"]
        assert ds.attrs["engine"] == "serial" and "engine: serial" in ds.attrs["history"]
        assert ds.attrs["package_version"] == __version__
        assert json.loads(ds.attrs["chunk_engines"]) == {"serial": study.n_chunks}
        for name in list(ds.data_vars) + list(ds.coords):
            assert "long_name" in ds[name].attrs, name
        for name in ("U0_crit", "f_crit", "P_sub_crit", "eta", "gap"):
            assert "units" in ds[name].attrs, name
    assert not parts_dir(out).exists()  # cleaned up after success


# -- the cluster ----------------------------------------------------------------------------------
@pytest.mark.slow
def test_two_worker_cluster_matches_serial(tmp_path, client):
    assert len(client.scheduler_info()["workers"]) == 2
    study = threshold_study(eta=(1.2, 2.0, 4.0), gap_mm=(0.15, 0.3, 0.6), chunk_size=2)
    a = run_sweep(study, tmp_path / "dist.nc", client=client, progress=False)
    b = run_sweep(study, tmp_path / "serial.nc", serial=True, progress=False)
    with cube(a) as da, cube(b) as db:
        xr.testing.assert_identical(da.drop_attrs(), db.drop_attrs())
        assert (da.status == "ok").all()
        assert da.attrs["engine"] == f"dask scheduler {client.scheduler.address} (2 workers at start)"
        assert da.attrs["engine"] in da.attrs["history"] and db.attrs["engine"] == "serial"


@pytest.mark.slow
def test_worker_death_loses_and_duplicates_nothing(tmp_path, client):
    study = threshold_study(chunk_size=1)
    fn = functools.partial(die_once, str(tmp_path / "died"))
    out = run_sweep(study, tmp_path / "c.nc", client=client, point_fn=fn, progress=False, keep_parts=True)
    assert (tmp_path / "died").exists()  # a worker really died
    with cube(out) as ds:
        expect = ds.eta * ds.gap * 1e3
        ok = ds.status == "ok"
        assert int(ok.sum()) == study.n_points - 1
        np.testing.assert_array_equal(ds.U0_crit.where(ok).values, expect.where(ok).values)
        # the chunks the dead worker held were computed again, and the cube says so
        redone = json.loads(ds.attrs["chunk_redone"])
        assert set(redone) == {"lost with a worker"} and redone["lost with a worker"] >= 1, redone
        assert ds.attrs["redone"].endswith("lost with a worker)")
    assert missing_chunks(study, out) == []  # the store kept every chunk


# -- resume ---------------------------------------------------------------------------------------
def test_resume_after_deleted_parts_computes_only_missing(tmp_path):
    study = threshold_study(chunk_size=2)  # 6 points, 3 chunks
    out = tmp_path / "c.nc"
    run_sweep(study, out, serial=True, point_fn=fake_point, keep_parts=True, progress=False)
    assert len(CALLS) == 6
    first = xr.load_dataset(out)
    import zarr
    zarr.open_group(str(checkpoint_path(study, out)), mode="r+")["chunk_record"][1] = ""  # forget chunk 1
    CALLS.clear()
    run_sweep(study, out, serial=True, point_fn=fake_point, keep_parts=True, progress=False)
    assert len(CALLS) == len(study.chunk_indices(1)) == 2
    assert CALLS == [study.point(i) for i in study.chunk_indices(1)]
    xr.testing.assert_identical(first.drop_attrs(), xr.load_dataset(out).drop_attrs())


def test_resume_after_interrupt(tmp_path, capsys):
    study = threshold_study(chunk_size=2)
    out = tmp_path / "c.nc"
    with pytest.raises(Interrupt):
        run_sweep(study, out, serial=True, point_fn=interrupting_point, progress=False)
    assert not out.exists()
    assert missing_chunks(study, out) == [1, 2]  # chunk 0 saved, chunk 1 died half-way
    CALLS.clear()
    run_sweep(study, out, serial=True, point_fn=fake_point)
    assert len(CALLS) == 4
    assert "resuming, 2 of 6 points already done" in capsys.readouterr().err
    with cube(out) as ds:
        assert ds.sizes == {"eta": 3, "gap": 2}
        assert int((ds.status == "ok").sum()) == 5


def test_changed_study_does_not_reuse_parts(tmp_path):
    out = tmp_path / "c.nc"
    a = threshold_study(gap_mm=(0.2, 0.3))
    run_sweep(a, out, serial=True, point_fn=fake_point, keep_parts=True, progress=False)
    CALLS.clear()
    b = threshold_study(gap_mm=(0.2, 0.35))
    assert a.spec_hash != b.spec_hash
    run_sweep(b, out, serial=True, point_fn=fake_point, progress=False)
    assert len(CALLS) == b.n_points
    with cube(out) as ds:
        assert ds.gap.values[-1] == pytest.approx(0.35e-3)


# -- failure isolation ----------------------------------------------------------------------------
def test_raising_point_is_recorded_and_others_go_on(tmp_path):
    out = run_sweep(threshold_study(), tmp_path / "c.nc", serial=True, point_fn=fake_point, progress=False)
    with cube(out) as ds:
        bad = ds.sel(eta=3.0, gap=0.3e-3, method="nearest")
        assert bad.status.item() == "failed"
        assert "RuntimeError: synthetic failure at eta=3" == bad.message.item()
        assert math.isnan(bad.U0_crit.item())
        assert int((ds.status == "ok").sum()) == 5


def test_invalid_parameter_combination_fails_that_point_only(tmp_path):
    # each value is valid on its own, but f1 = 200 Hz with f2 = 150 Hz breaks f1 < f2
    # (on sidlof2005_fscale, whose base f2 = 244 Hz lets each axis value be applied on its own)
    study = parse_study({"preset": "sidlof2005_fscale",
                         "axes": {"f1": {"values": [100.0, 200.0], "unit": "Hz"},
                                  "f2": {"values": [0.15, 0.25], "unit": "kHz"}},
                         "threshold": {"criticality": "none"}}, name="f1f2")
    out = run_sweep(study, tmp_path / "c.nc", serial=True, progress=False)
    with cube(out) as ds:
        assert ds.f2.values.tolist() == [150.0, 250.0]
        assert ds.status.values.tolist() == [["ok", "ok"], ["failed", "ok"]]
        msg = ds.message.sel(f1=200.0, f2=150.0).item()
        assert msg.startswith("invalid parameters: f2 = 150.0 Hz") and "f1 = 200.0" in msg
        assert np.isnan(ds.U0_crit.sel(f1=200.0, f2=150.0).item())
        assert np.isfinite(ds.U0_crit.sel(f1=100.0, f2=250.0).item())


def test_blown_up_run_is_failed_with_message(tmp_path, monkeypatch):
    import phonation_sweep.solvers.simulate as sim

    def fake_simulate(params, U0, duration, **kw):
        ds = xr.Dataset(coords={"time": [0.0]})
        ds.attrs.update(status="blew_up" if U0 > 3 else "failed", message=f"synthetic at U0={U0}")
        return ds

    monkeypatch.setattr(sim, "simulate", fake_simulate)
    study = parse_study({"axes": {"eta": {"values": [2.0], "unit": "1"}},
                         "nonlinear": {"U0": {"values": [2.5, 3.5], "unit": "m/s"},
                                       "duration": {"value": 0.01, "unit": "s"}}})
    out = run_sweep(study, tmp_path / "c.nc", serial=True, progress=False)
    with cube(out) as ds:
        assert list(ds.run_status.values[0]) == ["failed", "failed"]
        assert ds.run_message.values[0, 1] == "blew_up: synthetic at U0=3.5"
        assert ds.status.item() == "failed"  # nonlinear-only study: a failed run fails the point
        assert np.isnan(ds.F0.values).all()


def test_nonlinear_run_equals_direct_simulate(tmp_path):
    from phonation_sweep.analysis.measures import vibration_measures
    from phonation_sweep.solvers.simulate import simulate

    study = parse_study({"axes": {"eta": {"values": [2.0], "unit": "1"}},
                         "threshold": {"criticality": "none"},
                         "nonlinear": {"U0_ratio": [1.2], "duration": {"value": 0.15, "unit": "s"},
                                       "initial": "equilibrium"}}, name="nl")
    out = run_sweep(study, tmp_path / "c.nc", serial=True, progress=False)
    with cube(out) as ds:
        pt = ds.isel(eta=0, U0_ratio=0)
        U0 = 1.2 * pt.U0_crit.item()
        assert pt.U0_run.item() == U0
        m = vibration_measures(simulate(get_preset("sidlof2005").with_overrides({"eta": 2.0}), U0, 0.15,
                                        initial="equilibrium"))
        for k in ("F0", "amplitude", "max_glottal_area", "peak_impact_stress"):
            assert pt[k].item() == m[k] or (math.isnan(m[k]) and math.isnan(pt[k].item())), k
        assert pt.regular.item() == float(m["regular"])
        assert pt.run_state.item() == m["state"]
        assert ds.F0.attrs["units"] == "Hz" and ds.max_glottal_area.attrs["units"] == "m^2"


# -- command line ---------------------------------------------------------------------------------
def test_cli_smoke_study(tmp_path, capsys):
    out = tmp_path / "smoke.nc"
    assert main(["sweep", str(ROOT / "studies" / "smoke.toml"), "--out", str(out), "--serial"]) == 0
    cap = capsys.readouterr()
    study = load_study(ROOT / "studies" / "smoke.toml")
    assert f"{study.n_points}/{study.n_points} points (100%)" in cap.err
    assert "left" in cap.err
    with cube(out) as ds:
        assert (ds.status == "ok").all() and np.isfinite(ds.U0_crit).all()
        runs = ds.run_status.squeeze("U0_ratio")
        # both runs (inlet = flow, 1.2 U0_crit) close the glottis, and while it is closed the rigid
        # source's flow is dropped: a quarter to a third of it here, above the 5 % of validity.flow_discarded, so
        # each is out of validity with its numbers kept (a run that stayed open could be "ok")
        ran = runs == "out_of_validity"
        assert int(ran.sum()) == 2 and int((runs == "skipped").sum()) == 4  # [nonlinear] where
        assert ran.sel(eta=3.0, gap=0.25e-3).item() and ran.sel(eta=1.5, gap=0.25e-3).item()
        msgs = ds.run_message.squeeze("U0_ratio").where(ran, drop=True).values.ravel()
        assert all("source flow discarded during closure" in str(m) for m in msgs), msgs
        assert np.isfinite(ds.F0.where(ran)).sum() == 2
        assert np.isnan(ds.F0.where(runs == "skipped")).all()
        import tomllib  # the study travels with the cube: parsing it back gives the same study
        again = parse_study(tomllib.loads(ds.attrs["study_toml"]), name="smoke")
        assert again.spec_hash == ds.attrs["study_hash"] == study.spec_hash


def test_cli_bad_study_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('[axes.gap]\nvalues = [0.2]\nunit = "Hz"\n[threshold]\n')
    assert main(["sweep", str(bad), "--out", str(tmp_path / "x.nc"), "--serial"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "gap" in err and "'Hz'" in err
    assert not (tmp_path / "x.nc").exists()


def test_lyapunov_criticality_is_kept(tmp_path):
    from phonation_sweep.solvers.threshold import find_threshold

    study = parse_study({"axes": {"eta": {"values": [2.0], "unit": "1"}},
                         "threshold": {"criticality": "lyapunov"}}, name="ly")
    out = run_sweep(study, tmp_path / "c.nc", serial=True, progress=False)
    direct = find_threshold(get_preset("sidlof2005").with_overrides({"eta": 2.0})).to_dict()
    with cube(out) as ds:
        assert ds.lyapunov.item() == direct["lyapunov"] and np.isfinite(direct["lyapunov"])
        assert ds.criticality.item() == flag_word("criticality", direct["criticality"]) != "not_computed"


@pytest.mark.slow
def test_cli_sweep_on_existing_scheduler(tmp_path, client, capsys):
    out = tmp_path / "s.nc"
    assert main(["sweep", str(ROOT / "studies" / "smoke.toml"), "--out", str(out), "--quiet",
                 "--scheduler", client.scheduler.address]) == 0
    assert "6 points (6 ok)" in capsys.readouterr().out
    with cube(out) as ds:
        # the smoke study's [nonlinear] where runs 2 of its 6 points (test_cli_smoke_study)
        assert int(np.isfinite(ds.F0).sum()) == 2 and (ds.status == "ok").all()


def test_malformed_point_result_fails_that_point_only(tmp_path):
    def bad_result(study, values):
        if values["eta"] == 2.0:
            return {"status": "ok", "U0_crit": "not a number"}
        return fake_point(study, values)

    out = run_sweep(threshold_study(), tmp_path / "c.nc", serial=True, point_fn=bad_result, progress=False)
    with cube(out) as ds:
        row = ds.sel(eta=2.0)
        assert (row.status == "failed").all() and row.message.values[0].startswith("ValueError")
        assert np.isnan(row.U0_crit).all()
        assert (ds.sel(eta=1.5).status == "ok").all()
