"""The compiled tier's dispatchers (numba): imported by ``physics/kernel.py`` only when the process
runs compiled, so the interpreted tier never imports numba.

``_OneSpecialisation`` drops literal argument types before numba looks for or compiles an overload
(one specialisation per kernel); ``_ByAddress`` also publishes each overload under a stable symbol
that compiled callers call instead of linking the callee (``physics/kernel.py``'s docstring says why
and what it costs); ``_Lazy`` is compiled on the first call that runs (``kernel_lazy.py``).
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


def dispatcher(f, literal: tuple[str, ...], cache: bool, by_address: bool, options: dict,
               lazy: bool | str = False):
    """The compiled kernel of ``f`` (``kernel``'s arguments); ``f`` itself under NUMBA_DISABLE_JIT."""
    if config.DISABLE_JIT:
        return f
    if options.get("inline", "never") != "never":
        # inlined at numba's IR level: no dispatch of its own, so a plain njit
        return njit(cache=cache, **options)(f)
    positions = frozenset(i for i, name in enumerate(inspect.signature(f).parameters) if name in literal)
    cls = _Lazy if lazy else _ByAddress if by_address else _OneSpecialisation
    disp = cls(py_func=f, locals={}, targetoptions={"nopython": True, **options})
    disp._literal_positions = positions
    if lazy:
        disp._restype_spec = "none" if lazy is True else lazy
    if cache:
        disp.enable_caching()
    return disp


def njit_function(f, options: dict):
    """numba's ``njit(**options)(f)``."""
    return njit(**options)(f)
