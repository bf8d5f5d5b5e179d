"""Whether numba's on-disk cache holds a kernel, read from numba's cache index without importing
numba (nor the kernel's module), so that the command line can choose its tier
(``cli/tier.py``) before anything is compiled or imported.

numba (0.5x-0.6x) keeps, per cached function, an index ``<module>.<qualname>-<line>.py<XY>.nbi``
(``line``: the function's first line, its first decorator's) in ``NUMBA_CACHE_DIR/<dir>_<sha1 of
the source directory>`` when that variable is set, else in the ``__pycache__`` beside the source
when that is writable.  The index is numba's version (a pickle), then a pickle of (the source
file's sha256, {overload key: data file}); numba discards an index whose version or source hash
differs.  :func:`cached` reads it the same way, with the numba classes inside the keys replaced by
stand-ins (nothing of numba is imported), and answers None whenever numba would look elsewhere
(a user-wide cache, a numba config file) or the index cannot be read as expected: the caller then
takes the compiled tier, which is always right.
"""
from __future__ import annotations

import ast
import hashlib
import io
import os
import pickle
import sys
from importlib import metadata
from pathlib import Path


class _StandIn:
    """Any object of a pickle's foreign classes: accepts whatever it is built from."""

    def __new__(cls, *args, **kwargs):
        return object.__new__(cls)

    def __init__(self, *args, **kwargs):
        pass

    def __setstate__(self, state):
        pass

    def __call__(self, *args, **kwargs):
        return _StandIn()


class _Unpickler(pickle.Unpickler):
    """Plain containers as they are; every class or function named in the pickle a stand-in."""

    def find_class(self, module, name):
        return _StandIn


def first_line(source: Path, qualname: str) -> int | None:
    """The first line of the function ``qualname`` in ``source`` as its code object gives it
    (``co_firstlineno``: its first decorator's line), or None if it is not defined there."""
    tree = ast.parse(source.read_text())
    scope, node = tree.body, None
    for part in qualname.split("."):
        node = next((n for n in scope if isinstance(n, (ast.FunctionDef, ast.ClassDef)) and n.name == part), None)
        if node is None:
            return None
        scope = node.body
    return min([d.lineno for d in node.decorator_list] + [node.lineno])


def index_path(source: Path, qualname: str) -> Path | None:
    """Where numba keeps the cache index of ``qualname`` defined in ``source``; None where numba's
    choice of directory is not the two this module knows (module docstring)."""
    source = Path(os.path.abspath(source))
    if Path(".numba_config.yaml").exists() or os.environ.get("NUMBA_CACHE_LOCATOR_CLASSES"):
        return None
    line = first_line(source, qualname)
    if line is None:
        return None
    cache_dir = os.environ.get("NUMBA_CACHE_DIR", "")
    if cache_dir:
        parent = str(source.parent)
        folder = Path(cache_dir) / f"{source.parent.name}_{hashlib.sha1(parent.encode()).hexdigest()}"
    else:
        folder = source.parent / "__pycache__"
        if not os.access(folder if folder.exists() else source.parent, os.W_OK):
            return None     # numba would use its user-wide cache
    name = f"{source.stem}.{qualname}-{line}.py{sys.version_info[0]}{sys.version_info[1]}"
    return folder / f"{name}{getattr(sys, 'abiflags', '')}.nbi"


def cached(source: Path, qualname: str) -> bool | None:
    """True when numba's cache index for ``qualname`` of ``source`` is current (numba's version,
    the source's hash) and lists an overload; False when it does not; None when this cannot be told
    (the caller should assume compiled code is wanted)."""
    try:
        path = index_path(source, qualname)
        if path is None:
            return None
        if not path.exists():
            return False
        with open(path, "rb") as f:
            version = pickle.load(f)
            data = f.read()
        if version != metadata.version("numba"):
            return False
        stamp, overloads = _Unpickler(io.BytesIO(data)).load()
        if stamp != hashlib.sha256(Path(source).read_bytes()).digest():
            return False
        return bool(overloads)
    except Exception:       # numba changed its format, an unreadable file: cannot tell
        return None
