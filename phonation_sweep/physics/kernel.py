"""``kernel``: numba's ``njit(cache=True)`` compiling one specialisation per argument type, and
optionally called from other compiled functions by address instead of linked into them.

A plain numba dispatcher called from another compiled function is typed with the caller's
argument types as they are, literals included: ``_rate`` passing ``phase=1`` or a search passing
``broyden=True`` and ``False`` compiles a second copy of the callee (and of everything below it)
for each literal value.  For the right-hand side of the model that doubled the cold compile.

``kernel`` makes the dispatcher drop literal values (``types.unliteral``) before it looks for or
compiles an overload, except for the parameters named in ``literal``: those are meant to
specialise.  Called from Python nothing changes (Python values are never literal).  Omitted
optional arguments still specialise (numba's ``omitted`` type), so compiled callers pass every
argument.

``by_address=True``: numba links a callee's whole module (and everything linked into it) into
every compiled caller and optimises and generates machine code for it again there, so a large
callee called from several separately compiled functions (the model's right-hand side under the
threshold search, the equilibria, the batched rates and the integrators) costs one more LLVM pass
over it per caller.  A ``by_address`` kernel is compiled once: each of its overloads is published
under a stable symbol name (module, name and argument types; ``llvmlite.binding.add_symbol``), and
a compiled caller declares that symbol and calls it with numba's calling convention (exceptions
propagate as from a linked call) without linking anything.  A caller loaded from numba's cache
re-publishes the symbols it calls before its machine code is loaded (numba's ``reload_init`` hook
of a compile result), which compiles or loads the callee first.  Results are bit for bit those of
a linked call (the same machine code of the callee; numba compiles without fast-math, so inlining
never changes the arithmetic).  The call costs what a call with the callee's (exploded) arguments
costs, about 0.1 us: use it on functions that run for microseconds, not on small helpers.

Two tiers run the same Python source.  The compiled tier (numba, ``cache=True``) is the default:
the library, sweeps and their workers, long simulations.  The interpreted tier returns each
kernel as the plain Python function (numba is then never imported; ``njit`` here does the same for
the helpers inlined at numba's IR level), for commands whose work costs less interpreted than the
compile they would otherwise pay (``cli/tier.py`` holds the command line's cost rule).  The tier
is chosen once per process, before the first kernel is defined: :func:`choose_tier` (the command
line) or the environment variable ``PHONATION_SWEEP_JIT`` (``on``/``auto``: compiled, ``off``:
interpreted; ``NUMBA_DISABLE_JIT=1`` also means interpreted).  Once a kernel module is imported,
the tier stays what it was.
"""
from __future__ import annotations

import os

#: the environment variable that chooses the tier: on (compiled), off (interpreted), auto
ENV = "PHONATION_SWEEP_JIT"
JIT_CHOICES = ("auto", "on", "off")

_compiled: bool | None = None       # the process's tier once decided (True: numba)


def jit_setting() -> str:
    """``PHONATION_SWEEP_JIT``'s value (``auto`` when unset); ValueError naming it if not one of
    auto, on, off."""
    value = os.environ.get(ENV, "auto").strip().lower() or "auto"
    if value not in JIT_CHOICES:
        raise ValueError(f"{ENV}={value!r} is not allowed: must be one of {', '.join(JIT_CHOICES)}")
    return value


def _numba_disabled() -> bool:
    """NUMBA_DISABLE_JIT set (read as numba reads it, without importing numba)."""
    text = os.environ.get("NUMBA_DISABLE_JIT", "0").strip()
    try:
        return bool(int(text))
    except ValueError:
        return False


def choose_tier(compiled: bool) -> bool:
    """Decide the process's tier (True: compiled) unless it is decided already (a kernel module
    was imported, or this was called before); returns the tier in force."""
    global _compiled
    if _compiled is None:
        _compiled = bool(compiled) and not _numba_disabled()
    return _compiled


def is_compiled() -> bool:
    """The process's tier, deciding it if nobody has: compiled unless ``PHONATION_SWEEP_JIT=off``
    or ``NUMBA_DISABLE_JIT=1`` (library users get the compiled tier)."""
    if _compiled is None:
        choose_tier(jit_setting() != "off")
    return _compiled


def kernel(func=None, *, literal: tuple[str, ...] = (), cache: bool = True, by_address: bool = False,
           lazy: bool | str = False, **options):
    """``@kernel`` or ``@kernel(literal=("flag",), by_address=True, inline=...)``:
    ``njit(cache=True, **options)`` with one specialisation per non-literal argument type, called
    by address from compiled callers if ``by_address`` (the module docstring), or through a
    pointer and compiled on the first call that runs if ``lazy`` (``kernel_lazy.py``; True for a
    function that returns nothing, else its numba return type, e.g. ``"UniTuple(float64, 2)"``);
    in the interpreted tier the function itself."""
    def wrap(f):
        if not is_compiled():
            return f
        from .kernel_jit import dispatcher
        return dispatcher(f, literal, cache, by_address, options, lazy)

    return wrap if func is None else wrap(func)


def njit(func=None, **options):
    """numba's ``njit(**options)`` in the compiled tier, the function itself in the interpreted one
    (for the helpers that are inlined at numba's IR level, ``inline="always"``)."""
    def wrap(f):
        if not is_compiled():
            return f
        from .kernel_jit import njit_function
        return njit_function(f, options)

    return wrap if func is None else wrap(func)


def is_cached(disp) -> bool:
    """True when the compiled function ``disp`` needs no compiling: it is compiled in this process
    or numba's on-disk cache (``NUMBA_CACHE_DIR`` or ``__pycache__``) holds an overload of it for its
    current source.  False for an interpreted kernel (a plain function)."""
    if getattr(disp, "overloads", None):
        return True
    cache_file = getattr(getattr(disp, "_cache", None), "_cache_file", None)
    if cache_file is None:
        return False
    try:
        return bool(cache_file._load_index())
    except Exception:       # an unreadable index is a cache numba will rebuild: not cached
        return False


def __getattr__(name: str):
    """The compiled tier's machinery under its former names (numba's cache files written before it
    moved to ``kernel_jit`` pickle ``kernel._Republish`` by reference)."""
    if name in ("_Republish", "_ByAddress", "_OneSpecialisation", "_publish", "_symbol"):
        from . import kernel_jit
        return getattr(kernel_jit, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
