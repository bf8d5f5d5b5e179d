"""The two tiers of physics/kernel.py give the same results; the interpreted tier never imports
numba; the command line's ``auto`` rule (cli/tier.py) and its reading of numba's cache index."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]

#: each case, computed in both tiers: (name, preset overrides, what to run)
CASES = [
    ("preset threshold, Lyapunov", {}, ("threshold", {})),
    ("cavity inlet threshold", {"inlet": "cavity"}, ("threshold", {"criticality": "none"})),
    ("closure of the glottis (divergence)", {"L1_over_L": 0.6, "l_over_L": 0.2, "g_closure": 0.1225e-3},
     ("threshold", {"U0_range": (0.01, 20), "criticality": "none"})),
    ("flow inlet run with an impact", {}, ("simulate", {"U0": 4.0, "duration": 0.017})),
    ("cavity inlet run", {"inlet": "cavity"}, ("simulate", {"U0": 2.8, "duration": 0.01})),
]


def _fingerprint(obj):
    """Every number of a result, exactly (floats as hex), for a bit-for-bit comparison."""
    if isinstance(obj, dict):
        return {str(k): _fingerprint(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_fingerprint(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [obj.dtype.str, list(obj.shape), obj.tobytes().hex()]
    if isinstance(obj, (float, np.floating)):
        return float(obj).hex()
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


#: the cases of the fast test tier (the slow one runs them all)
FAST = ("preset threshold, Lyapunov", "flow inlet run with an impact")


def compute_cases(names=None) -> dict:
    """The fingerprints of CASES (those named in ``names``, default all) in this process's tier (a
    run: its variables and its attributes without the clock's)."""
    from phonation_sweep.physics.presets import get_preset
    from phonation_sweep.solvers.simulate import simulate
    from phonation_sweep.solvers.threshold import find_threshold

    out = {}
    for name, overrides, (what, kw) in CASES:
        if names is not None and name not in names:
            continue
        p = get_preset("sidlof2005").with_overrides(overrides)
        if what == "threshold":
            out[name] = _fingerprint(find_threshold(p, **kw).to_dict())
        else:
            ds = simulate(p, **kw)
            attrs = {k: v for k, v in ds.attrs.items() if k not in ("history", "wall_time")}
            out[name] = _fingerprint({"vars": {k: ds[k].values for k in ds.variables}, "attrs": attrs})
    return out


def _interpreted(code: str) -> str:
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg", PHONATION_SWEEP_JIT="off")
    run = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True,
                         timeout=600)
    assert run.returncode == 0, run.stderr
    return run.stdout


def _compare_tiers(names):
    """Compute the cases ``names`` here (compiled) and in an interpreted process; both the same."""
    from phonation_sweep.physics.kernel import is_compiled

    assert is_compiled()        # the test process: the library's default tier
    code = ("import json, sys\nsys.path.insert(0, 'tests')\nfrom test_tiers import compute_cases\n"
            "from phonation_sweep.physics.kernel import is_compiled\n"
            f"res = compute_cases({tuple(names)!r})\n"
            "print(json.dumps({'cases': res, 'compiled': is_compiled(), "
            "'numba': sorted(m for m in sys.modules if m.split('.')[0] in ('numba', 'llvmlite'))}))")
    other = json.loads(_interpreted(code))
    assert other["compiled"] is False and other["numba"] == []
    here = compute_cases(names)
    assert set(here) == set(names) == set(other["cases"])
    for name in names:
        assert json.loads(json.dumps(here[name])) == other["cases"][name], name
    return here


def test_the_tiers_agree_bit_for_bit_and_the_interpreted_one_never_imports_numba():
    here = _compare_tiers(FAST)
    assert here["flow inlet run with an impact"]["attrs"]["n_impacts"] >= 1
    assert here["preset threshold, Lyapunov"]["criticality"] == "subcritical"


@pytest.mark.slow
def test_the_tiers_agree_bit_for_bit_on_the_airway_inlets_and_a_closure():
    here = _compare_tiers([name for name, *_ in CASES])
    closure = here["closure of the glottis (divergence)"]
    assert closure["kind"] == "divergence" and "closes" in closure["message"]


def test_params_differ_by_at_most_a_few_ulp_between_the_tiers():
    """numba computes ``s**3`` of the fold shape's Hermite pieces as products, CPython with pow():
    the exported rest geometry (``dH_dV`` and what derives from it) may differ in its last bits;
    nothing else does."""
    from phonation_sweep.physics.presets import get_preset
    from phonation_sweep.physics.report import resolved_parameters
    from phonation_sweep.cli.common import _jsonable

    here = _jsonable(resolved_parameters(get_preset("sidlof2005")))
    code = ("import json\nfrom phonation_sweep.physics.presets import get_preset\n"
            "from phonation_sweep.physics.report import resolved_parameters\n"
            "from phonation_sweep.cli.common import _jsonable\n"
            "print(json.dumps(_jsonable(resolved_parameters(get_preset('sidlof2005')))))")
    other = json.loads(_interpreted(code))
    assert set(here) == set(other)

    def compare(a, b, where):
        if isinstance(a, dict):
            assert set(a) == set(b), where
            for k in a:
                compare(a[k], b[k], f"{where}.{k}")
        elif isinstance(a, list):
            assert len(a) == len(b), where
            for i, (x, y) in enumerate(zip(a, b)):
                compare(x, y, f"{where}[{i}]")
        elif isinstance(a, float):
            assert abs(a - b) <= 4 * np.spacing(abs(a)), (where, a, b)
        else:
            assert a == b, where

    compare(here, other, "params")


def test_cache_index_is_read_as_numba_reads_it():
    import phonation_sweep.physics.model as model
    import phonation_sweep.solvers.adaptive as adaptive
    import phonation_sweep.solvers.threshold_search as search
    from phonation_sweep.physics import kernel_cache
    from phonation_sweep.physics.kernel import is_cached

    for mod, name in ((model, "evaluate"), (adaptive, "integrate_adaptive"), (search, "_find_fast")):
        disp = getattr(mod, name)
        assert kernel_cache.index_path(Path(mod.__file__), name) == Path(disp._cache._cache_file._index_path)
        answer = kernel_cache.cached(Path(mod.__file__), name)
        if not disp.overloads:      # not compiled in this process: numba's own reading of its index
            assert answer == is_cached(disp)
    assert kernel_cache.cached(Path(model.__file__), "no_such_function") is None


def test_an_empty_cache_directory_is_cold(monkeypatch, tmp_path):
    from phonation_sweep.cli.tier import kernels_cached

    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert kernels_cached("simulate") is False


def _args(command, **kw):
    base = {"threshold": dict(criticality="lyapunov", sensitivities=None),
            "simulate": dict(duration=0.2)}.get(command, {})
    return SimpleNamespace(command=command, **{**base, **kw})


def test_auto_rule(monkeypatch):
    from phonation_sweep.cli import tier
    from phonation_sweep.physics.presets import get_preset

    seed = get_preset("sidlof2005")
    asked = []

    def cache(answer):
        monkeypatch.setattr(tier, "kernels_cached", lambda kernel_set: asked.append(kernel_set) or answer)

    cache(False)    # a cold cache: never asked where the interpreted work is below a warm start
    assert tier.auto_tier(_args("threshold"), seed)[0] is False and asked == []
    assert tier.auto_tier(_args("params"), seed)[0] is False
    assert tier.auto_tier(_args("simulate", duration=0.01), seed)[0] is False and asked == []
    compiled, why = tier.auto_tier(_args("simulate"), seed)     # 0.2 s: interpreted < the compile
    assert compiled is False and "interpreted" in why and asked == ["simulate"]
    assert tier.auto_tier(_args("simulate", duration=5.0), seed)[0] is True      # a long run compiles
    assert tier.auto_tier(_args("threshold", criticality="ramp"), seed)[0] is True
    assert tier.auto_tier(_args("threshold"), get_preset("ishizaka_flanagan1972"))[0] is True
    for command in ("sweep", "calibrate", "locus", "bifurcation"):
        assert tier.auto_tier(_args(command), seed)[0] is True
    pressure = seed.with_overrides({"inlet": "pressure"})
    assert tier.auto_tier(_args("threshold"), pressure)[0] is False      # cold: 14 s < the compile
    cache(True)
    assert tier.auto_tier(_args("threshold"), pressure)[0] is True       # warm: compiled is cheaper
    assert tier.auto_tier(_args("simulate"), seed)[0] is True
    assert tier.auto_tier(_args("threshold"), seed)[0] is False
    cache(None)     # the cache cannot be read: compiled
    assert tier.auto_tier(_args("simulate"), seed)[0] is True


def test_main_called_by_a_program_keeps_the_process_tier(capsys):
    from phonation_sweep.cli import main
    from phonation_sweep.physics.kernel import is_compiled

    assert main(["threshold", "--json", "--criticality", "none"]) == 0
    assert json.loads(capsys.readouterr().out)["kind"] == "flutter" and is_compiled()
    assert main(["threshold", "--jit", "off", "--json", "--criticality", "none"]) == 0   # decided: stays
    assert is_compiled()


def test_a_bad_setting_is_one_line():
    env = dict(os.environ, PYTHONPATH=str(ROOT), PHONATION_SWEEP_JIT="fast")
    run = subprocess.run([sys.executable, "-m", "phonation_sweep", "threshold"], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 2 and run.stderr.strip().splitlines() == [
        "error: PHONATION_SWEEP_JIT='fast' is not allowed: must be one of auto, on, off"]


@pytest.mark.slow
def test_sweep_workers_run_compiled_whatever_the_client_runs(monkeypatch):
    from distributed import Client

    from phonation_sweep.physics.kernel import is_compiled
    from phonation_sweep.sweeps.cluster import local_cluster

    monkeypatch.setenv("PHONATION_SWEEP_JIT", "off")
    with local_cluster(1) as cluster, Client(cluster) as client:
        assert list(client.run(is_compiled).values()) == [True]


def test_the_command_line_runs_a_threshold_interpreted_without_numba_and_gives_the_compiled_answer(capsys):
    """``python -m phonation_sweep threshold --json`` (the entry point, ``--jit auto``): numba is never
    imported (``-X importtime`` lists every import) and the JSON is the compiled tier's, character
    for character."""
    from phonation_sweep.cli import main

    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    env.pop("PHONATION_SWEEP_JIT", None)
    run = subprocess.run([sys.executable, "-X", "importtime", "-m", "phonation_sweep", "threshold", "--json",
                          "--criticality", "none"], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    imported = [line.rsplit("|", 1)[-1].strip() for line in run.stderr.splitlines() if line.startswith("import time:")]
    assert "numpy" in imported and not [m for m in imported if m.split(".")[0] in ("numba", "llvmlite")]
    assert main(["threshold", "--json", "--criticality", "none"]) == 0      # this process: compiled
    assert run.stdout == capsys.readouterr().out


def test_the_command_line_imports_no_kernel_before_it_decides():
    """The decision is made in ``main`` after parsing: importing the command line and building its
    parser must not have imported a kernel module (which would fix the tier first)."""
    code = ("import sys\nfrom phonation_sweep.cli.main import build_parser\nbuild_parser()\n"
            "from phonation_sweep.physics import kernel\n"
            "print(kernel._compiled, sorted(m for m in sys.modules if m.startswith('phonation_sweep.solvers')))")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True,
                         timeout=120, check=True).stdout
    assert out.strip() == "None []"
