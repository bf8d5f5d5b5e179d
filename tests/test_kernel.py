"""physics/kernel.py: a kernel called from compiled code compiles one specialisation per argument
type, whatever literal values its callers pass (except the parameters it names as literal).
The kernels here are not cached on disk, so each run compiles them and counts what it compiled."""
from phonation_sweep.physics.kernel import kernel


@kernel(cache=False)
def _scaled(x, k):
    return x * k


@kernel(literal=("flag",), cache=False)
def _flagged(x, flag):
    return x + 1.0 if flag else x


@kernel(cache=False)
def _caller(x):
    # literal ints 1, 2 and 3 and the literal bools True and False
    return _scaled(x, 1) + _scaled(x, 2) + _scaled(x, 3) + _flagged(x, True) + _flagged(x, False)


def test_literal_arguments_share_one_specialisation():
    assert _caller(2.0) == 2.0 * 6 + 3.0 + 2.0
    assert len(_scaled.overloads) == 1
    (sig,) = _scaled.overloads
    assert "Literal" not in str(sig)


def test_named_literal_parameters_still_specialise():
    _caller(1.0)
    assert len(_flagged.overloads) == 2
    assert all("Literal" in str(sig) for sig in _flagged.overloads)


def test_python_calls_are_unchanged():
    assert _scaled(1.5, 4) == 6.0
    assert _scaled.py_func(1.5, 4) == 6.0


# -- by_address: compiled callers call the callee by its published symbol, without linking it

@kernel(by_address=True, cache=False)
def _published(y, k, out):
    if k < 0:
        raise ValueError("k must be >= 0")
    for i in range(y.shape[0]):
        out[i] = y[i] * k + 1.0


@kernel(cache=False)
def _publishing_caller(y, out):
    s = 0.0
    for k in range(3):
        _published(y, float(k), out)
        s += out[0]
    return s


def test_by_address_calls_give_the_linked_results_and_link_nothing():
    import numpy as np
    y, out = np.array([2.0, 3.0]), np.empty(2)
    assert _publishing_caller(y, out) == 1.0 + 3.0 + 5.0
    assert list(out) == [5.0, 7.0]
    (sig,) = _publishing_caller.signatures
    ir = _publishing_caller.inspect_llvm(sig)
    assert 'declare' in ir and "phonation_sweep.byaddr." in ir
    # the callee's body (its loop's multiply-add) is nowhere in the caller's module
    assert "_published" not in ir.replace("phonation_sweep.byaddr.test_kernel._published", "")


def test_by_address_calls_propagate_exceptions():
    import numpy as np
    import pytest

    @kernel(cache=False)
    def negative(y, out):
        _published(y, -1.0, out)

    with pytest.raises(ValueError, match="k must be >= 0"):
        negative(np.ones(2), np.empty(2))


_CACHED_MODULE = '''
import numpy as np
from phonation_sweep.physics.kernel import kernel

@kernel(by_address=True)
def callee(y, out):
    for i in range(y.shape[0]):
        out[i] = 2.0 * y[i]

@kernel
def caller(y, out):
    callee(y, out)
    return out.sum()
'''


def test_by_address_caller_loaded_from_the_cache_finds_its_callee(tmp_path):
    """A caller loaded from numba's cache in a fresh process publishes its callee first (numba's
    reload_init hook), whether or not the callee was used before."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    (tmp_path / "byaddr_mod.py").write_text(_CACHED_MODULE)
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"),
           "PYTHONPATH": os.pathsep.join([str(tmp_path), str(Path(__file__).resolve().parents[1])])}
    code = ("import numpy as np, byaddr_mod as m; y = np.arange(3.0); o = np.empty(3); "
            "print(m.caller(y, o), m.caller.stats.cache_hits.total(), m.callee.stats.cache_hits.total())")
    runs = [subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)
            for _ in range(2)]
    assert [r.returncode for r in runs] == [0, 0], runs[-1].stderr
    assert runs[0].stdout.split() == ["6.0", "0", "0"]     # compiled
    assert runs[1].stdout.split() == ["6.0", "1", "1"]     # both loaded from the cache
