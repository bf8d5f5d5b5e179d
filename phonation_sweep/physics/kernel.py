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
"""
from __future__ import annotations

import hashlib
import importlib
import inspect
from dataclasses import dataclass

from llvmlite import binding as llvm
from numba import config, njit, types
from numba.core import cgutils
from numba.core.imputils import impl_ret_new_ref
from numba.core.registry import CPUDispatcher

from .kernel_lazy import LazyCalls


class _OneSpecialisation(CPUDispatcher):
    """A CPU dispatcher that types calls from compiled code with unliteral arguments."""

    _literal_positions: frozenset = frozenset()

    def _unliteral_args(self, args, kws):
        """(pysig, argument types) of a call from compiled code: literal values dropped except at
        the literal positions."""
        pysig, args = self._compiler.fold_argument_types(args, kws)
        return pysig, tuple(a if i in self._literal_positions else types.unliteral(a) for i, a in enumerate(args))

    def get_call_template(self, args, kws):
        return super().get_call_template(self._unliteral_args(args, kws)[1], {})


def _symbol(py_func, args) -> str:
    """The stable name an overload of ``py_func`` for the argument types ``args`` is published under."""
    digest = hashlib.sha1(str(tuple(args)).encode()).hexdigest()[:20]
    return f"phonation_sweep.byaddr.{py_func.__module__}.{py_func.__qualname__}.{digest}"


@dataclass(frozen=True)
class _Republish:
    """Run before a cached caller is loaded: publish the callee's overload for ``args`` again
    (compiling or loading it).  A value (hashable, picklable by reference to its module)."""
    module: str
    qualname: str
    args: tuple

    def __call__(self):
        disp = importlib.import_module(self.module)
        for part in self.qualname.split("."):
            disp = getattr(disp, part)
        disp.compile(self.args)     # loads or compiles it; add_overload publishes it
        _publish(disp, disp.overloads[self.args])


def _publish(disp, cres) -> None:
    """Make the compiled overload ``cres`` of ``disp`` callable by its stable symbol, and make the
    calls from compiled code use that symbol instead of linking ``cres``'s library."""
    fndesc = cres.fndesc
    args = tuple(cres.signature.args)
    name = _symbol(disp.py_func, args)
    llvm.add_symbol(name, cres.library.get_pointer_to_function(fndesc.llvm_func_name))
    republish = _Republish(disp.py_func.__module__, disp.py_func.__qualname__, args)

    def call_by_symbol(context, builder, sig, argvals):
        fnty = context.call_conv.get_function_type(fndesc.restype, fndesc.argtypes)
        fn = cgutils.get_or_insert_function(builder.module, fnty, name)
        status, retval = context.call_conv.call_function(builder, fn, fndesc.restype, fndesc.argtypes, argvals)
        with cgutils.if_unlikely(builder, status.is_error):
            context.call_conv.return_status_propagate(builder, status)
        context.active_code_library._reload_init.add(republish)
        return impl_ret_new_ref(context, builder, fndesc.restype, retval)

    call_by_symbol.signature = fndesc.argtypes
    call_by_symbol.libs = ()
    ctx = disp.targetctx
    if cres.entry_point in ctx._defns:
        ctx.remove_user_function(cres.entry_point)
    ctx.insert_func_defn([(call_by_symbol, cres.entry_point, fndesc.argtypes)])


class _ByAddress(_OneSpecialisation):
    """``_OneSpecialisation`` whose overloads compiled callers call by symbol (module docstring)."""

    def add_overload(self, cres):
        super().add_overload(cres)
        if not cres.objectmode:
            _publish(self, cres)


class _Lazy(LazyCalls, _OneSpecialisation):
    """``_OneSpecialisation`` whose compiled callers call it through a pointer and compile it on
    the first call that runs (``kernel_lazy.py``)."""

    def _symbol_of(self, args) -> str:
        return _symbol(self.py_func, args)


def kernel(func=None, *, literal: tuple[str, ...] = (), cache: bool = True, by_address: bool = False,
           lazy: bool | str = False, **options):
    """``@kernel`` or ``@kernel(literal=("flag",), by_address=True, inline=...)``:
    ``njit(cache=True, **options)`` with one specialisation per non-literal argument type, called
    by address from compiled callers if ``by_address`` (the module docstring), or through a
    pointer and compiled on the first call that runs if ``lazy`` (``kernel_lazy.py``; True for a
    function that returns nothing, else its numba return type, e.g. ``"UniTuple(float64, 2)"``)."""
    def wrap(f):
        if config.DISABLE_JIT:
            return f
        positions = frozenset(i for i, name in enumerate(inspect.signature(f).parameters) if name in literal)
        cls = _Lazy if lazy else _ByAddress if by_address else _OneSpecialisation
        disp = cls(py_func=f, locals={}, targetoptions={"nopython": True, **options})
        disp._literal_positions = positions
        if lazy:
            disp._restype_spec = "none" if lazy is True else lazy
        if cache:
            disp.enable_caching()
        return disp

    if options.get("inline", "never") != "never":
        # inlined at numba's IR level: no dispatch of its own, so a plain njit
        return njit(cache=cache, **options) if func is None else njit(cache=cache, **options)(func)
    return wrap if func is None else wrap(func)


def is_cached(disp) -> bool:
    """True when the compiled function ``disp`` needs no compiling: it is compiled in this process
    or numba's on-disk cache (``NUMBA_CACHE_DIR`` or ``__pycache__``) holds an overload of it for its
    current source."""
    if getattr(disp, "overloads", None):
        return True
    cache_file = getattr(getattr(disp, "_cache", None), "_cache_file", None)
    if cache_file is None:
        return False
    try:
        return bool(cache_file._load_index())
    except Exception:       # an unreadable index is a cache numba will rebuild: not cached
        return False
