"""What a new user meets on the command line: Ctrl-C, errors, summaries, --version, presets,
--set of derived axes, --help defaults, progress lines."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from phonation_sweep import __version__
from phonation_sweep.cli import main
from phonation_sweep.physics.presets import PRESETS, get_preset
from phonation_sweep.sweeps.study import parse_study
from phonation_sweep.sweeps.sweep import run_sweep

ROOT = Path(__file__).resolve().parents[1]


def _interrupt(args, cwd, wait_for: str, timeout: float = 600.0, prelude: str = ""):
    """Start the CLI in its own process group, send SIGINT to the group (as a terminal's Ctrl-C
    does) once ``wait_for`` appears on stderr, and return (returncode, stderr).

    No fixed sleep: the signal goes only after the progress marker, so a loaded machine (a slow
    compile, a slow start) delays the signal instead of sending it too early. A thread reads stderr,
    so a child that never prints the marker fails the test after ``timeout`` s instead of hanging it;
    the child is killed on any failure. ``prelude``: Python run in the child before cli.main (as
    ``python -m phonation_sweep`` runs it)."""
    import queue
    import threading

    env = dict(os.environ, PYTHONUNBUFFERED="1")
    # a terminal's shell starts a command with SIGINT at its default; a process that ignores SIGINT
    # passes the ignore on to its children (a pytest-xdist worker may), and Python then never
    # raises KeyboardInterrupt: give the child the terminal's default
    code = (f"import signal\nsignal.signal(signal.SIGINT, signal.default_int_handler)\n{prelude}\n"
            f"from phonation_sweep.cli import main\nraise SystemExit(main({list(args)!r}))")
    p = subprocess.Popen([sys.executable, "-c", code], cwd=cwd, env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    lines: queue.Queue = queue.Queue()
    threading.Thread(target=lambda: [lines.put(ln) for ln in iter(p.stderr.readline, "")] + [lines.put(None)],
                     daemon=True).start()
    seen: list[str] = []
    try:
        deadline = time.monotonic() + timeout
        while not any(wait_for in ln for ln in seen):
            try:
                line = lines.get(timeout=max(0.0, deadline - time.monotonic()))
            except queue.Empty:
                pytest.fail(f"no {wait_for!r} on stderr within {timeout} s:\n" + "".join(seen))
            if line is None:
                pytest.fail(f"exited ({p.wait()}) before {wait_for!r} appeared:\n" + "".join(seen))
            seen.append(line)
        os.killpg(p.pid, signal.SIGINT)
        p.wait(timeout=timeout)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    while (line := lines.get(timeout=timeout)) is not None:
        seen.append(line)
    p.stdout.close()
    return p.returncode, "".join(seen)


@pytest.mark.slow
def test_ctrl_c_in_simulate_is_one_line_exit_130_nothing_written(tmp_path):
    """Ctrl-C during a run: exit 130, one line, no file (not even a partial or temporary one).

    The child prints a progress line after every segment (PROGRESS_INTERVAL = 0, not the 3 s of
    wall time that a fast integrator might finish 20 s within), and the signal goes after the first
    one, with 19.95 simulated seconds still to run whatever the machine's load."""
    out = tmp_path / "sim.nc"
    rc, err = _interrupt(["simulate", "--U0", "2.8", "--duration", "20", "--out", str(out)], tmp_path,
                         wait_for="  simulated ",
                         prelude="import phonation_sweep.solvers.simulate as s; s.PROGRESS_INTERVAL = 0.0")
    assert rc == 130, err
    assert err.rstrip().splitlines()[-1] == "interrupted" and "Traceback" not in err, err
    assert not out.exists() and not list(tmp_path.iterdir()), list(tmp_path.iterdir())


@pytest.mark.slow
def test_ctrl_c_in_dask_sweep_is_one_line_exit_130_no_worker_tracebacks(tmp_path):
    (tmp_path / "long.toml").write_text(
        'title = "long runs"\npreset = "sidlof2005"\n[axes.eta]\nvalues = [1.5, 1.75, 2.0, 2.25, 2.5, 3.0]\nunit = "1"\n'
        '[nonlinear]\nU0 = {values = [2.8], unit = "m/s"}\nduration = {value = 0.4, unit = "s"}\n'
        'measures = ["F0"]\n')
    out = tmp_path / "long.nc"
    rc, err = _interrupt(["sweep", "long.toml", "--out", str(out), "--workers", "2"], tmp_path,
                         wait_for="points (")
    assert rc == 130, err
    assert err.rstrip().splitlines()[-1] == "interrupted", err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err and "distributed" not in err, err
    assert not out.exists()
    # the checkpoint store holds complete, verified chunks only, and no interrupt recorded as a failure
    from phonation_sweep.sweeps.cube import encode_flag
    from phonation_sweep.sweeps.store import CheckpointStore
    from phonation_sweep.sweeps.study import load_study
    from phonation_sweep.sweeps.sweep import checkpoint_path

    study = load_study(tmp_path / "long.toml")
    path = checkpoint_path(study, out)
    if path.exists():
        store = CheckpointStore(path, study, create=False)
        warnings = []
        todo = store.verify(warn=warnings.append)
        assert not warnings, warnings
        for k in set(range(study.n_chunks)) - set(todo):
            status = np.asarray(store.read_chunk(k)[2]["status"])
            assert set(status.tolist()) <= {encode_flag("status", "ok")}, "an interrupt was recorded as a failure"


def test_bad_output_parent_is_one_line_exit_2(tmp_path, capsys):
    afile = tmp_path / "afile"
    afile.write_text("x")
    for args in (["simulate", "--U0", "2.8", "--duration", "0.001", "--out", str(afile / "sim.nc")],
                 ["export", str(ROOT / "studies" / "smoke.toml"), "--csv", str(afile / "x.csv")],
                 ["sweep", str(ROOT / "studies" / "smoke.toml"), "--out", str(afile / "sub" / "c.nc")],
                 ["locus", "--out", str(afile / "l.png")]):
        assert main(args) == 2, args
        err = capsys.readouterr().err
        assert err.startswith("error: ") and err.count("\n") == 1 and str(afile) in err, err
        assert "is a file" in err


@pytest.mark.slow
def test_blow_up_prints_its_reason_and_exits_1(tmp_path):
    out = tmp_path / "b.nc"
    r = subprocess.run([sys.executable, "-m", "phonation_sweep", "simulate", "--U0", "2.8", "--duration", "0.05",
                        "--set", "dt=1e-3", "--set", "rtol=0", "--out", str(out)],   # fixed RK4 steps of 1 ms blow up
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 1, r.stderr
    with xr.open_dataset(out) as ds:
        assert ds.attrs["status"] == "blew_up"
        assert ds.attrs["message"] and ds.attrs["message"] in r.stdout, r.stdout


def _state_point(study, v):
    """A synthetic point whose two runs settle differently (F0 = NaN when not settled)."""
    eta = v["eta"]
    state = {1.5: ["periodic", "unsettled"], 2.0: ["subharmonic", "periodic"]}.get(eta)
    if state is None:
        return {"status": "failed", "message": "synthetic"}
    return {"status": "ok", "message": "", "U0_crit": 2.0, "f_crit": 150.0, "kind": "flutter",
            "criticality": "none", "P_sub_crit": 500.0, "U0_run": [2.2, 2.4],
            "run_status": ["ok", "ok"], "run_message": ["", ""], "run_state": state,
            "F0": [150.0 if s != "unsettled" else np.nan for s in state]}


def test_sweep_summary_counts_runs_by_state(tmp_path, capsys, monkeypatch):
    import phonation_sweep.sweeps.sweep as sweep_mod

    monkeypatch.setattr(sweep_mod, "evaluate_point", _state_point)   # what the serial runner calls
    study = tmp_path / "states.toml"
    study.write_text('title = "states"\npreset = "sidlof2005"\n[axes.eta]\nvalues = [1.5, 2.0, 3.0]\nunit = "1"\n'
                     '[threshold]\ncriticality = "none"\n[nonlinear]\nU0_ratio = [1.1, 1.2]\n'
                     'duration = {value = 0.1, unit = "s"}\nmeasures = ["F0"]\n')
    assert main(["sweep", str(study), "--out", str(tmp_path / "s.nc"), "--serial", "--quiet"]) == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    assert "3 points (2 ok, 1 failed)" in line, line
    assert "6 runs" in line and "2 periodic" in line and "1 unsettled" in line and "1 subharmonic" in line
    assert "2 failed" in line, line       # the failed point's two runs
    assert "6 ok" not in line and "4 ok" not in line


def test_rerun_of_up_to_date_cube_is_reused_and_force_recomputes(tmp_path, capsys, monkeypatch):
    from phonation_sweep.sweeps.sweep_summary import cube_is_up_to_date

    study_file = tmp_path / "states.toml"
    study_file.write_text('title = "tiny"\npreset = "sidlof2005"\n[axes.eta]\nvalues = [1.5, 2.0]\nunit = "1"\n'
                          '[threshold]\ncriticality = "none"\n')
    out = tmp_path / "tiny.nc"
    assert main(["sweep", str(study_file), "--out", str(out), "--serial", "--quiet"]) == 0
    first = out.stat().st_mtime_ns
    capsys.readouterr()
    calls = []
    import phonation_sweep.sweeps.sweep as sweep_mod
    monkeypatch.setattr(sweep_mod, "run_chunk", lambda *a, **k: calls.append(a) or 0)
    assert main(["sweep", str(study_file), "--out", str(out), "--serial", "--quiet"]) == 0
    said = capsys.readouterr().out
    assert "up to date" in said and "reused" in said and "--force" in said, said
    assert out.stat().st_mtime_ns == first and not calls
    monkeypatch.undo()
    assert main(["sweep", str(study_file), "--out", str(out), "--serial", "--quiet", "--force"]) == 0
    assert out.stat().st_mtime_ns != first and "up to date" not in capsys.readouterr().out
    # a cube written by other code (e.g. before a preset changed) is not up to date
    import netCDF4
    with netCDF4.Dataset(out, "a") as nc:
        nc.source = "phonation_sweep 0.0.1 (git 000000000000)"
    from phonation_sweep.sweeps.study import load_study as _load
    assert not cube_is_up_to_date(_load(study_file), out)
    # an edited study is not up to date
    study_file.write_text(study_file.read_text().replace("[1.5, 2.0]", "[1.5, 2.5]"))
    from phonation_sweep.sweeps.study import load_study
    assert not cube_is_up_to_date(load_study(study_file), out)


def test_stale_parts_of_an_older_study_are_reported_with_how_to_remove(tmp_path, capsys):
    study_file = tmp_path / "tiny.toml"
    study_file.write_text('title = "tiny"\npreset = "sidlof2005"\n[axes.eta]\nvalues = [1.5, 2.0]\nunit = "1"\n'
                          '[threshold]\ncriticality = "none"\nU0_range = {start = 0.5, stop = 4, unit = "m/s"}\n')
    out = tmp_path / "tiny.nc"
    old = tmp_path / "tiny.nc.parts" / "0123456789abcdef-000000.npz"
    old.parent.mkdir()
    old.write_bytes(b"x" * 10)
    assert main(["sweep", str(study_file), "--out", str(out), "--serial", "--quiet"]) == 0
    err = capsys.readouterr().err
    assert "0123456789abcdef" in err and "rm " in err and str(old.parent) in err, err
    from phonation_sweep.sweeps.study import load_study
    from phonation_sweep.sweeps.sweep_summary import stale_checkpoints
    assert stale_checkpoints(load_study(study_file), out) == [old]


def test_version_and_presets(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0 and capsys.readouterr().out.strip() == f"phonation-sweep {__version__}"
    assert main(["presets"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert [ln.split()[0] for ln in lines] == list(PRESETS)
    assert all(len(ln.split(None, 1)) == 2 and "``" not in ln for ln in lines), lines


def test_set_accepts_derived_study_axes(capsys):
    import json
    base = get_preset("sidlof2005")
    assert main(["params", "--json", "--set", "frequency_scale=1.2", "--set", "shape_scale=0.9"]) == 0
    d = json.loads(capsys.readouterr().out)["parameters"]
    assert d["f1"] == pytest.approx(1.2 * base.structure.f1) and d["f2"] == pytest.approx(1.2 * base.structure.f2)
    assert d["shape_scale"] == 0.9
    assert main(["params", "--set", "frequency_scale=1.2", "--set", "f1=100"]) == 2
    assert main(["params", "--set", "frequency_scale=abc"]) == 2
    err = capsys.readouterr().err
    assert "frequency_scale" in err and "Traceback" not in err


@pytest.mark.parametrize("cmd,options", [
    (["threshold"], ["--U0-min", "--U0-max", "--tol"]),
    (["locus"], ["--out"]),
    (["measures"], ["--n-settle"]),
    (["simulate"], ["--initial", "--duration"]),
])
def test_help_shows_defaults(cmd, options, capsys):
    with pytest.raises(SystemExit):
        main(cmd + ["--help"])
    text = " ".join(capsys.readouterr().out.split())
    for opt in options:
        after = text.split(opt, 2)[-1][:200]
        assert "(default:" in after, (opt, after)


def test_progress_line_is_real_time_factor_and_rare(monkeypatch, capsys, preset):
    import phonation_sweep.solvers.simulate as sim

    clock = iter(np.arange(0.0, 1e4, 0.5))     # each call of the clock advances 0.5 s
    monkeypatch.setattr(sim._time, "perf_counter", lambda: float(next(clock)))
    sim.simulate(preset, 2.8, 0.5, progress=True)
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    # 10 segments of 0.05 s, one clock tick each: a line at most every PROGRESS_INTERVAL = 3 s
    assert 1 <= len(lines) <= 10 * 0.5 / sim.PROGRESS_INTERVAL + 1, lines
    assert all(ln.strip().startswith("simulated ") and "x real time" in ln and "s/s" not in ln for ln in lines)


def test_simulate_time_left_is_timed_after_the_warm_up_segment(monkeypatch, capsys, preset):
    import re

    import phonation_sweep.solvers.simulate as sim

    # the clock: 0 at the start, 20 s for the first segment (numba compile / cache load), then 0.5 s
    # for each later segment of 0.05 s simulated, so the true time left after segment k is (20 - k) 0.5 s
    clock = iter([0.0] + [20.0 + 0.5 * k for k in range(100)])
    monkeypatch.setattr(sim._time, "perf_counter", lambda: float(next(clock)))
    sim.simulate(preset, 2.8, 1.0, progress=True)
    lines = [ln.strip() for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert lines[0].startswith("simulated 0.050 of 1.000 s") and "estimating" in lines[0], lines
    timed = [(float(m[1]), float(m[2])) for ln in lines[1:]
             for m in [re.search(r"simulated ([\d.]+) of .*, ([\d.]+) s left", ln)] if m]
    assert len(timed) == len(lines) - 1 >= 2, lines
    for t, left in timed:
        assert left == pytest.approx((1.0 - t) / 0.05 * 0.5, abs=0.51), (t, left, lines)


def test_sweep_time_left_is_timed_after_the_first_chunk():
    import io

    from phonation_sweep.sweeps.sweep import Progress

    now = [0.0]
    out = io.StringIO()
    prog = Progress("p", 10, interval=3.0, stream=out, clock=lambda: now[0])
    now[0] = 30.0                       # the first chunk: worker start-up and compilation
    prog.update(1)
    for _ in range(9):                  # then 1 point every 4 s
        now[0] += 4.0
        prog.update(1)
    lines = out.getvalue().splitlines()
    assert "1/10 points" in lines[0] and "estimating" in lines[0] and "s left" not in lines[0], lines
    assert "2/10 points" in lines[1] and "32s left" in lines[1], lines    # 8 points at 4 s
    assert "10/10 points" in lines[-1] and "0s left" in lines[-1]


def test_a_cube_given_as_a_run_is_one_line_exit_2(tmp_path, capsys):
    import xarray as xr

    cube = tmp_path / "cube.nc"
    xr.Dataset({"U0_crit": ("eta", np.array([2.0, 2.1]))}, coords={"eta": [1.5, 2.0]}).to_netcdf(cube)
    for cmd in (["audio", str(cube), "--out", str(tmp_path / "a.wav")], ["measures", str(cube)]):
        assert main(cmd) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "not a run file" in err, err
    assert not (tmp_path / "a.wav").exists()


@pytest.mark.slow
def test_broken_pipe_is_not_a_traceback(tmp_path):
    import subprocess
    import sys

    p = subprocess.run(f"{sys.executable} -m phonation_sweep params --json | head -c 10", shell=True,
                       capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert "Traceback" not in p.stderr and "BrokenPipe" not in p.stderr, p.stderr
