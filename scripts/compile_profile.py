"""Which kernels a command compiles, and where each compilation spends its time (numba's event API).

    NUMBA_CACHE_DIR=$(mktemp -d) .venv/bin/python scripts/compile_profile.py threshold --json

Runs the CLI command given (here with an empty numba cache, so everything it uses compiles) and
prints to stderr every compilation numba reports (``numba:compile`` events), largest first: CPU s
including and excluding the compilations nested in it, and the exclusive time split into LLVM
(every call into llvmlite's library: function and module optimisation, machine code, linking),
numba's type inference, numba's lowering to LLVM IR (without the LLVM calls made inside it) and
the rest (bytecode analysis, SSA, numba-level inlining, cache writing); then the nesting depth,
the function, and ``LIT`` where the signature holds a literal or an omitted argument (a
specialisation of its own; see physics/kernel.py).  With a warm cache it prints nothing but the
totals.
"""
from __future__ import annotations

import sys
import time
from collections import Counter
from pathlib import Path

from llvmlite.binding import ffi
from numba.core import event

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


class _Timer(event.Listener):
    """Per compilation: [inclusive s, exclusive s, depth, name, argument types, LLVM s, Counter of
    exclusive s per compiler pass]."""

    def __init__(self):
        self.records, self._stack, self._passes = [], [], []

    def on_start(self, ev):
        self._stack.append([time.process_time(), 0.0, 0.0, Counter()])

    def on_end(self, ev):
        t0, nested, llvm, passes = self._stack.pop()
        dt = time.process_time() - t0
        if self._stack:
            self._stack[-1][1] += dt
        f = getattr(ev.data.get("dispatcher"), "py_func", None)
        name = f"{f.__module__}.{f.__qualname__}" if f else str(ev.data.get("dispatcher"))
        self.records.append((dt, dt - nested, len(self._stack), name, str(ev.data.get("args")), llvm, passes))

    def llvm_call(self, dt):
        if self._stack:
            self._stack[-1][2] += dt

    def pass_started(self):
        self._passes.append([time.process_time(), 0.0])

    def pass_ended(self, name):
        t0, nested = self._passes.pop()
        dt = time.process_time() - t0
        if self._passes:
            self._passes[-1][1] += dt
        if self._stack:
            self._stack[-1][3][name.split(" [")[0]] += dt - nested


class _Passes(event.Listener):
    """Forwards ``numba:run_pass`` events to the timer."""

    def __init__(self, timer):
        self.timer = timer

    def on_start(self, ev):
        self.timer.pass_started()

    def on_end(self, ev):
        self.timer.pass_ended(ev.data["name"])


def _time_llvm(timer):
    """Wrap llvmlite's library calls so that their CPU time is added to the compilation running."""
    call = ffi._lib_fn_wrapper.__call__

    def timed(self, *args, **kwargs):
        t0 = time.process_time()
        try:
            return call(self, *args, **kwargs)
        finally:
            timer.llvm_call(time.process_time() - t0)

    ffi._lib_fn_wrapper.__call__ = timed


def main(argv: list[str]) -> int:
    timer = _Timer()
    event.register("numba:compile", timer)
    event.register("numba:run_pass", _Passes(timer))
    _time_llvm(timer)
    t0 = time.process_time()
    from phonation_sweep.cli.main import main as cli

    try:
        rc = cli(argv)
    except SystemExit as exc:
        rc = exc.code
    total = time.process_time() - t0
    out = sys.stderr
    print("\n incl s  excl s    llvm  typing   lower   other depth function", file=out)
    for dt, ex, depth, name, args, llvm, passes in sorted(timer.records, key=lambda r: -r[1]):
        lit = " LIT" if ("Literal" in args or "omitted" in args) else ""
        typing = passes["nopython_type_inference"]
        lower = passes["native_lowering"] - llvm      # the LLVM calls made while lowering are in llvm
        print(f"{dt:7.2f} {ex:7.2f} {llvm:7.2f} {typing:7.2f} {lower:7.2f} {ex - llvm - typing - lower:7.2f} "
              f"{depth:5d} {name}{lit}", file=out)
    top = sum(r[0] for r in timer.records if r[2] == 0)
    llvm = sum(r[5] for r in timer.records)
    print(f"{len(timer.records)} compilations, {top:.2f} CPU s ({llvm:.2f} in LLVM); the whole command "
          f"{total:.2f} CPU s", file=out)
    return rc or 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
