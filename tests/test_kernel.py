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


#: a callee and a compiled caller, the callee's decorator options to format in
_CACHED_MODULE = '''
from phonation_sweep.physics.kernel import kernel

@kernel({})
def callee(y, out):
    for i in range(y.shape[0]):
        out[i] = 2.0 * y[i]

@kernel
def caller(y, out, flag):
    if flag:
        callee(y, out)
    return out.sum()
'''


def _fresh_processes(tmp_path, name, source, codes):
    """Run each of ``codes`` in a fresh Python process, one after the other, with the module
    ``name`` (``source``) importable and one numba cache directory; their stdout split in words."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    (tmp_path / f"{name}.py").write_text(source)
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"),
           "PYTHONPATH": os.pathsep.join([str(tmp_path), str(Path(__file__).resolve().parents[1])])}
    runs = [subprocess.run([sys.executable, "-c", c], env=env, capture_output=True, text=True, timeout=300)
            for c in codes]
    assert [r.returncode for r in runs] == [0] * len(codes), runs[-1].stderr
    return [r.stdout.split() for r in runs]


def test_by_address_caller_loaded_from_the_cache_finds_its_callee(tmp_path):
    """A caller loaded from numba's cache in a fresh process publishes its callee first (numba's
    reload_init hook), whether or not the callee was used before."""
    code = ("import numpy as np, byaddr_mod as m; y = np.arange(3.0); o = np.empty(3); "
            "print(m.caller(y, o, True), m.caller.stats.cache_hits.total(), m.callee.stats.cache_hits.total())")
    runs = _fresh_processes(tmp_path, "byaddr_mod", _CACHED_MODULE.format("by_address=True"), [code, code])
    assert runs[0] == ["6.0", "0", "0"]     # compiled
    assert runs[1] == ["6.0", "1", "1"]     # both loaded from the cache


# -- lazy: compiled callers call the callee through a pointer and compile it on the first call

@kernel(lazy=True, cache=False)
def _lazy(y, k, out):
    if k < 0:
        raise ValueError("k must be >= 0")
    n = y.shape[0]
    while n > 0:
        n -= 1
        out[n] = 1.0 + k * y[n]


@kernel(cache=False)
def _lazy_caller(y, out, flag, k):
    if flag:
        _lazy(y, k, out)
        return out[0] + out[-1]
    return -1.0


def test_lazy_callee_compiles_only_when_a_call_runs():
    import numpy as np
    import pytest
    y, out = np.array([2.0, 3.0]), np.empty(2)
    assert _lazy_caller(y, out, False, 2.0) == -1.0
    assert len(_lazy_caller.overloads) == 1 and len(_lazy.overloads) == 0    # typed, not compiled
    assert _lazy_caller(y, out, True, 2.0) == 5.0 + 7.0
    assert list(out) == [5.0, 7.0]
    (sig,) = _lazy.overloads
    assert "Literal" not in str(sig)
    (csig,) = _lazy_caller.signatures
    assert "phonation_sweep.byaddr.test_kernel._lazy." in _lazy_caller.inspect_llvm(csig)
    with pytest.raises(ValueError, match="k must be >= 0"):     # exceptions propagate
        _lazy_caller(y, out, True, -1.0)
    assert _lazy(y, 1.0, out) is None and list(out) == [3.0, 4.0]     # from Python: a dispatcher


def test_lazy_caller_loaded_from_the_cache_compiles_its_callee_on_first_call(tmp_path):
    """A cached caller publishes its callee's cell before loading (numba's reload_init hook) and
    still compiles or loads nothing of the callee until the branch runs."""
    code = ("import numpy as np, lazy_mod as m; y = np.arange(3.0); o = np.zeros(3); f = {}; "
            "print(m.caller(y, o, False), len(m.callee.overloads), m.caller(y, o, f), "
            "m.caller.stats.cache_hits.total(), m.callee.stats.cache_hits.total())")
    runs = _fresh_processes(tmp_path, "lazy_mod", _CACHED_MODULE.format("lazy=True"),
                            [code.format(f) for f in ("False", "True", "True")])
    assert runs[0] == ["0.0", "0", "0.0", "0", "0"]     # caller compiled, callee never
    assert runs[1] == ["0.0", "0", "6.0", "1", "0"]     # callee compiled on first call
    assert runs[2] == ["0.0", "0", "6.0", "1", "1"]     # both loaded from the cache


@kernel(lazy="Tuple((float64, int64))", cache=False)
def _lazy_pair(y, k):
    return y[0] * k, 3      # the literal 3 is returned as the declared int64


@kernel(cache=False)
def _pair_caller(y, flag):
    if flag:
        a, b = _lazy_pair(y, 2.0)
        return a + b
    return -1.0


def test_lazy_callee_returns_its_declared_type():
    import numpy as np
    y = np.array([1.5, 0.0])
    assert _pair_caller(y, False) == -1.0 and len(_lazy_pair.overloads) == 0
    assert _pair_caller(y, True) == 6.0
    (cres,) = _lazy_pair.overloads.values()
    assert str(cres.signature.return_type) == "Tuple(float64, int64)"
