"""The command line's execution tier (``physics/kernel.py``: the same kernels compiled by numba or
run by the interpreter): ``--jit {auto,on,off}``, default ``PHONATION_SWEEP_JIT`` or ``auto``.

``on`` compiles (numba, cached), ``off`` interprets (numba is not imported), ``auto`` takes the
cheaper in CPU by this rule, decided before any kernel module is imported:

* the interpreted cost of the command's work is estimated from the constants below (measured CPU
  seconds of the work alone, imports excluded);
* the compiled cost is the compile (:data:`COMPILE_S`) when numba's on-disk cache does not hold the
  command's kernels (read from numba's cache index, ``physics/kernel_cache.py``), else the
  compiled tier's fixed cost with a warm cache (:data:`LOAD_S`: numba's import and its first
  target refresh, the cache loads), plus the work compiled;
* interpreted where its estimate is the smaller; compiled where the cache cannot be read as
  expected, and for every command without an estimate: sweeps (whose worker processes always
  compile, ``sweeps/cluster.py``), calibrate, locus, bifurcation, sensitivity studies, measures,
  figures, a threshold with ``--criticality ramp`` (it integrates), a model family's preset.

So a threshold of the seed's flow inlet or ``params`` is always interpreted (its work costs less
than even a warm compiled start), the cavity and pressure inlets' thresholds and short
simulations are interpreted while the cache is cold, and a long simulation or anything with a
warm cache and much work is compiled.  ``scripts/performance_report.py`` measures the start-up
rows in both tiers (docs/performance.md, "Start-up").  The constants were measured on the 2-core
machine of issue 17 at load 1-5 and are measured again, beside these values, by
``benchmarks/bench_tiers.py`` (the work alone, each tier in its own process); the rule only has
to order two costs that differ by 10x or more, not to predict them.
"""
from __future__ import annotations

import sys
from pathlib import Path

from ..physics.families import is_family
from ..physics.kernel import ENV, JIT_CHOICES, choose_tier, jit_setting

#: CPU s of compiling a command's kernels with an empty cache (threshold 37-45 s, simulate about
#: 47 s on issue 17's machine; taken low so that the rule errs towards compiling)
COMPILE_S = 30.0
#: CPU s the compiled tier costs before any work with a warm cache (numba's import 0.47 s, its
#: target context's first refresh 0.56-0.76 s, the cache loads)
LOAD_S = 1.0
#: CPU s of one threshold of the seed's model interpreted (with the Lyapunov coefficient), per inlet
THRESHOLD_S = {"flow": 0.5, "cavity": 1.8, "pressure": 14.0}
#: the factor ``--sensitivities`` puts on a threshold's work (flow inlet, all parameters, measured)
SENSITIVITIES_FACTOR = 2.3
#: CPU s per simulated second at U0 = 2.8 m/s (pressure: P_lung = 2400 Pa), interpreted and compiled
SIMULATE_S = {"flow": 69.0, "cavity": 97.0, "pressure": 190.0}
SIMULATE_COMPILED_S = {"flow": 0.4, "cavity": 0.7, "pressure": 0.6}

#: the kernels whose cache entries say whether a command's compile is paid: (module file under the
#: package, function); the right-hand side is called by address, so it is cached on its own
_RHS = ("physics/model.py", "evaluate")
_KERNELS = {"threshold_flow": (("solvers/threshold_search.py", "_find_fast"), _RHS),
            "threshold_airways": (("physics/model.py", "evaluate_rows"), _RHS),
            "simulate": (("solvers/adaptive.py", "integrate_adaptive"), _RHS)}


def add_jit_option(parser) -> None:
    """``--jit`` on a command's parser."""
    parser.add_argument("--jit", choices=JIT_CHOICES, default=None,
                        help=f"run the solver compiled (on: numba, cached after its first compile), interpreted "
                             f"(off: no compile, slower per step) or whichever costs less for this command "
                             f"(auto; docs/performance.md, \"Start-up\") (default: {ENV} or auto)")


def estimate(args, params) -> tuple[float, float, str] | None:
    """(interpreted CPU s, compiled CPU s of the work alone, kernel set) of the command ``args``
    with the model ``params``, or None where the compiled tier is always taken."""
    command = getattr(args, "command", None)
    if command == "params":
        return 0.0, 0.0, ""
    if is_family(params) or command not in ("threshold", "simulate"):
        return None
    inlet = params.airways.inlet
    if command == "threshold":
        if args.criticality == "ramp":
            return None
        work = THRESHOLD_S[inlet] * (SENSITIVITIES_FACTOR if args.sensitivities else 1.0)
        return work, 0.0, "threshold_flow" if inlet == "flow" else "threshold_airways"
    duration = max(float(args.duration), 0.0)
    return duration * SIMULATE_S[inlet], duration * SIMULATE_COMPILED_S[inlet], "simulate"


def kernels_cached(kernel_set: str) -> bool | None:
    """Whether numba's cache holds every kernel of ``kernel_set`` (None: cannot tell)."""
    from ..physics.kernel_cache import cached

    root = Path(__file__).resolve().parents[1]
    answers = [cached(root / path, name) for path, name in _KERNELS.get(kernel_set, ())]
    if None in answers or not answers:
        return None
    return all(answers)


def auto_tier(args, params) -> tuple[bool, str]:
    """(compiled?, why) by the module docstring's rule."""
    est = estimate(args, params)
    if est is None:
        return True, ""
    interpreted, compiled_work, kernel_set = est
    if interpreted < LOAD_S + compiled_work:
        return False, ""
    warm = kernels_cached(kernel_set)
    if warm is None:
        return True, ""
    compiled = (LOAD_S if warm else COMPILE_S) + compiled_work
    if compiled <= interpreted:
        return True, ""
    return False, (f"running the solver interpreted (--jit auto): about {interpreted:.0f} CPU s of work, less "
                   f"than the {COMPILE_S:.0f} s or more of compiling that numba's empty cache would cost; "
                   f"--jit on compiles it once for faster runs")


def decide_tier(args, entry: bool) -> bool | None:
    """Choose the process's tier for the parsed command ``args`` (before any kernel module is
    imported) and return it (True: compiled), or None where this process's tier is left to the
    library (compiled unless ``PHONATION_SWEEP_JIT=off``).  ``entry``: the command line started
    this process (``main()`` without arguments); a program calling ``main([...])`` gets ``auto``'s
    rule only when it passes ``--jit auto``.  A tier decided earlier in the process stays."""
    choice = getattr(args, "jit", None)
    if choice is None:
        try:
            choice = jit_setting()
        except ValueError as exc:
            from .common import UsageError
            raise UsageError(str(exc)) from None
        if choice == "auto" and not entry:
            return None
    if choice in ("on", "off"):
        return choose_tier(choice == "on")
    from .common import resolve_params

    if getattr(args, "command", None) not in ("params", "threshold", "simulate"):
        return choose_tier(True)
    try:
        params = resolve_params(args)
    except Exception:       # bad input: the command itself reports it, before any kernel is needed
        return None
    compiled, why = auto_tier(args, params)
    tier = choose_tier(compiled)
    if why and not tier:
        print(why, file=sys.stderr, flush=True)
    return tier
