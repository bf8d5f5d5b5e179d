"""``kernel(lazy=True)``: a kernel that compiled callers call through a pointer, compiling it the
first time a call is actually made instead of when the caller compiles.

numba compiles every function a compiled caller may call while it types the caller, whether the
branch that calls it ever runs or not: the model's right-hand side serves every inlet, so a
command on the flow inlet compiled the airway inlets' ``aero_forces`` too (about 4-6 CPU s of a
cold ``threshold --json``).  A lazy kernel is typed without compiling it (its return type is
declared: ``kernel(lazy=True)`` returns nothing, ``kernel(lazy="Tuple((float64, int64))")`` that
type, and its overloads are compiled with it), and each compiled call site loads the address of
the overload for its argument types from a cell published under a stable symbol name
(``llvmlite.binding.add_symbol``).  While the cell is empty the call site first calls back into
Python (a ``ctypes`` callback, which takes the GIL), which compiles the overload or loads it from
numba's cache; every overload added to the dispatcher, compiled from Python or from the
callback, fills its cell.  The call itself uses numba's calling convention, as a linked call
does (exceptions propagate), so the results are bit for bit the same machine code's.  A caller
loaded from numba's cache publishes its cells again before its machine code is loaded (numba's
``reload_init`` hook), so a cached caller still compiles nothing until the branch runs.

Costs: one load and one predictable branch per call, and no inlining across the call (as
``by_address``): use it for functions that run for microseconds.
"""
from __future__ import annotations

import ctypes
import importlib
import sys
import traceback
from dataclasses import dataclass

from llvmlite import binding as llvm
from llvmlite import ir
from numba.core import cgutils, sigutils, types, typing
from numba.core.imputils import impl_ret_new_ref


_ENSURE = "phonation_sweep.lazy.ensure"
_cells: dict[str, ctypes.c_void_p] = {}     # symbol -> the cell holding the overload's address
_sites: dict[str, tuple[str, str, tuple]] = {}  # symbol -> (module, qualname, argument types)
_lowered: set[str] = set()                  # symbols whose call sites numba can lower


def _cell(name: str) -> ctypes.c_void_p:
    """The published cell of the overload ``name`` (created empty the first time)."""
    cell = _cells.get(name)
    if cell is None:
        cell = _cells[name] = ctypes.c_void_p(0)
        llvm.add_symbol(name, ctypes.addressof(cell))
    return cell


def _dispatcher(module: str, qualname: str):
    disp = importlib.import_module(module)
    for part in qualname.split("."):
        disp = getattr(disp, part)
    return disp


@ctypes.CFUNCTYPE(None, ctypes.c_char_p)
def _ensure(name):
    """Called from a compiled call site whose cell is empty: compile (or load) the overload; the
    dispatcher's ``add_overload`` fills the cell.  A failure is printed and leaves the cell empty,
    and the call site raises."""
    try:
        module, qualname, args = _sites[name.decode()]
        _dispatcher(module, qualname).compile(args)
    except BaseException:      # noqa: BLE001 - nothing may propagate through a C callback
        traceback.print_exc(file=sys.stderr)


llvm.add_symbol(_ENSURE, ctypes.cast(_ensure, ctypes.c_void_p).value)


@dataclass(frozen=True)
class _Site:
    """Run before a cached caller is loaded: publish the cell its call site reads (a value,
    picklable by reference to this module)."""
    name: str
    module: str
    qualname: str
    args: tuple

    def __call__(self):
        _sites[self.name] = (self.module, self.qualname, self.args)
        disp = _dispatcher(self.module, self.qualname)
        cres = disp.overloads.get(self.args)
        cell = _cell(self.name)
        if cres is not None and not cell.value:
            cell.value = cres.library.get_pointer_to_function(cres.fndesc.llvm_func_name)


class _LazyKey(str):
    """The implementation key of one lazy call signature (its symbol name)."""


class LazyCalls:
    """Mixed into a numba CPU dispatcher (``kernel._Lazy``): compiled callers call it through its
    cell (module docstring).  The dispatcher provides ``_unliteral_args(args, kws)`` (the
    argument types its overloads are compiled for) and ``_symbol_of(args)`` (the stable name)."""

    _restype_spec = "none"      # its return type, numba's name (set by ``kernel``)

    @property
    def restype(self):
        """The declared return type (a numba type): what compiled callers are typed with."""
        return eval(self._restype_spec, dict(vars(types)))     # noqa: S307 - our own decorator's text

    def compile(self, sig):
        """Compile for ``sig`` with the declared return type (a value returned is cast to it)."""
        args, restype = sigutils.normalize_signature(sig)
        return super().compile(self.restype(*args) if restype is None else sig)

    def add_overload(self, cres):
        if cres.signature.return_type != self.restype:
            raise TypeError(f"lazy kernel {self.py_func.__qualname__} returns {cres.signature.return_type}, "
                            f"declared {self.restype}")
        super().add_overload(cres)
        if not cres.objectmode:
            name = self._symbol_of(tuple(cres.signature.args))
            _cell(name).value = cres.library.get_pointer_to_function(cres.fndesc.llvm_func_name)

    def get_call_template(self, args, kws):
        pysig, args = self._unliteral_args(args, kws)
        name = self._symbol_of(args)
        if name not in _lowered:
            _lowered.add(name)
            _sites[name] = (self.py_func.__module__, self.py_func.__qualname__, args)
            _cell(name)
            self._insert_lowering(name, args)
        template = typing.make_concrete_template(f"LazyCallTemplate({self.py_func.__name__})",
                                                 key=self.py_func.__name__, signatures=[self.restype(*args)])
        return template, pysig, args, {}

    def get_overload(self, sig):
        """The implementation key of a compiled call (numba's lowering asks for it): the symbol."""
        args, _ = sigutils.normalize_signature(sig)
        return _LazyKey(self._symbol_of(tuple(args)))

    def _insert_lowering(self, name, args):
        site = _Site(name, self.py_func.__module__, self.py_func.__qualname__, args)

        restype = self.restype

        def call_through_cell(context, builder, sig, argvals):
            mod = builder.module
            fnty = context.call_conv.get_function_type(restype, args)
            cell = mod.globals.get(name)
            if cell is None:
                cell = ir.GlobalVariable(mod, ir.IntType(8).as_pointer(), name=name)
                cell.linkage = "external"
            ptr = builder.load(cell)
            with builder.if_then(cgutils.is_null(builder, ptr), likely=False):
                ensure = cgutils.get_or_insert_function(
                    mod, ir.FunctionType(ir.VoidType(), [ir.IntType(8).as_pointer()]), _ENSURE)
                builder.call(ensure, [context.insert_const_string(mod, name)])
            ptr = builder.load(cell)
            with cgutils.if_unlikely(builder, cgutils.is_null(builder, ptr)):
                context.call_conv.return_user_exc(
                    builder, RuntimeError, (f"could not compile {self.py_func.__qualname__}",))
            fn = builder.bitcast(ptr, fnty.as_pointer())
            status, retval = context.call_conv.call_function(builder, fn, restype, args, argvals)
            with cgutils.if_unlikely(builder, status.is_error):
                context.call_conv.return_status_propagate(builder, status)
            context.active_code_library._reload_init.add(site)
            return impl_ret_new_ref(context, builder, restype, retval)

        call_through_cell.signature = args
        call_through_cell.libs = ()
        self.targetctx.insert_func_defn([(call_through_cell, _LazyKey(name), args)])
