"""Compiled loops, built once at install or else just in time (numba).

A kernel module writes its loops as plain Python functions and ends with
``bind(globals(), exports, helpers)``: the loops it offers (``exports``: name -> numba signature)
and the ones they call (``helpers``: name -> numba options). Two ways compile the same functions
with the same options, so they do the same arithmetic:

* **ahead of time**, when the package is installed: ``setup.py`` calls :func:`compile_ahead`,
  which compiles the exports with ``numba.pycc`` into an extension module beside the kernel
  module (``_aot_<name>``). A process then calls them without importing numba, whose import and
  first load from its disk cache cost 0.4-0.7 s (the load imports all of numba's implementations).
  They take the argument types they were compiled for; a call with others goes to the JIT;
* **just in time**, with numba's disk cache, when that extension is absent (an install without a
  C compiler) or was built from another version of the kernel module's source (an edited
  checkout): the extension holds the digest of the source it was built from.

The extension targets the CPU it is built on (``host``, as numba's JIT does). Its functions hold the
GIL, so loops that threads run in parallel (``nogil``, the assembly task's sweep kernel) stay just
in time. numba.pycc is pending deprecation in numba (a successor is being developed): a numba
without it makes the install fall back to the JIT, as a missing C compiler does.
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import importlib.util
import os
import re
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["ahead_of_time", "bind", "compile_ahead", "extension_name", "source_digest"]

#: the kernel module being compiled ahead of time: :func:`bind` then makes numba dispatchers without
#: reading any extension (set by :func:`compile_ahead` while it runs)
_COMPILING: list[str] = []


def source_digest(path: str | os.PathLike[str]) -> int:
    """The first 56 bits of the SHA-256 of a kernel module's source file, the key an ahead-of-time
    extension is checked against (an int64, what a compiled function returns)."""
    return int.from_bytes(hashlib.sha256(Path(path).read_bytes()).digest()[:7], "big")


def extension_name(module: str) -> str:
    """The ahead-of-time extension of kernel module ``module``: ``pkg.mod`` -> ``pkg._aot_mod``."""
    package, _, name = module.rpartition(".")
    return f"{package}._aot_{name}" if package else f"_aot_{name}"


def bind(namespace: dict[str, Any], exports: Mapping[str, str], helpers: Mapping[str, Mapping[str, Any]]) -> None:
    """Replace a kernel module's plain loops in its ``namespace`` by compiled ones: the exports
    by the ahead-of-time extension's when it exists and was built from this source (behind a
    check of the arguments' types, :func:`_checked`), else every loop by a numba dispatcher
    (``cache=True, nogil=True`` and its options; the exports call the helpers through the module's
    globals, so those are dispatchers too)."""
    module, path = namespace["__name__"], namespace["__file__"]
    plain = {name: namespace[name] for name in (*helpers, *exports)}
    if module not in _COMPILING:
        try:
            extension = importlib.import_module(extension_name(module))
            built_from = extension.source_digest()
        except (ImportError, AttributeError):  # none, one numpy cannot load, or one without a digest
            extension, built_from = None, None
        if extension is not None and built_from == source_digest(path):
            @functools.cache
            def jit() -> dict[str, Any]:
                return _jit(namespace, plain, helpers, cache=True)

            for name, signature in exports.items():
                namespace[name] = _checked(getattr(extension, name), plain[name], signature, functools.partial(_one, jit, name))
            return
    namespace.update(_jit(namespace, plain, helpers, cache=module not in _COMPILING))


def _one(jit: Callable[[], dict[str, Any]], name: str) -> Any:
    return jit()[name]


def _jit(namespace: dict[str, Any], plain: Mapping[str, Callable[..., Any]], helpers: Mapping[str, Mapping[str, Any]],
         cache: bool) -> dict[str, Any]:
    """numba dispatchers of the plain loops, the helpers also put in the module's namespace."""
    import numba

    jitted = {name: numba.njit(cache=cache, nogil=True, **helpers.get(name, {}))(function) for name, function in plain.items()}
    namespace.update({name: jitted[name] for name in helpers})
    return jitted


#: the types an export's parameters may have (numba's names): float64, int64, bool
_SCALARS: dict[str, tuple[type, ...]] = {"f8": (float, np.float64), "i8": (int, np.int64), "b1": (bool, np.bool_)}


def _checked(compiled: Callable[..., Any], plain: Callable[..., Any], signature: str,
             jit: Callable[[], Callable[..., Any]]) -> Callable[..., Any]:
    """The ahead-of-time ``compiled`` loop for arguments of the types ``signature`` declares, and
    numba's JIT of the same function (made at the first call that needs it) for any others:
    numba.pycc's wrappers convert without checking (a float32 array where float64 was compiled is
    read as float64, out of its bounds), where the JIT compiles the types it is given. An array
    fits when it is a writeable, aligned ndarray of the dtype and dimensions (C-contiguous where
    ``::1``); a scalar when its type is exactly the declared one (an int for a float64 would
    round differently from the JIT's integer arithmetic). The parameters are arrays or scalars of
    f8, i8 and b1: the text after the signature's last ``(``."""
    fits: list[Callable[[Any], bool]] = []
    for code, dims in re.findall(r"(f8|i8|b1)(\[[^\]]*\])?", signature[signature.rindex("(") + 1:]):
        fits.append(_array_check(np.dtype(code), dims.count(",") + 1, dims.replace(" ", "").endswith("::1]")) if dims
                    else _scalar_check(_SCALARS[code]))

    @functools.wraps(plain)
    def call(*args: Any) -> Any:
        if len(args) == len(fits) and all(fit(a) for fit, a in zip(fits, args)):
            return compiled(*args)
        return jit()(*args)

    call.ahead_of_time = compiled  # type: ignore[attr-defined]
    return call


def _array_check(dtype: np.dtype, ndim: int, contiguous: bool) -> Callable[[Any], bool]:
    def fits(a: Any) -> bool:
        return (type(a) is np.ndarray and a.dtype == dtype and a.ndim == ndim and a.flags.aligned and a.flags.writeable
                and (a.flags.c_contiguous or not contiguous))
    return fits


def _scalar_check(types: tuple[type, ...]) -> Callable[[Any], bool]:
    def fits(a: Any) -> bool:
        return type(a) in types
    return fits


def ahead_of_time(module: Any) -> bool:
    """Whether a kernel module's exports are the ahead-of-time extension's (not numba dispatchers)."""
    return all(hasattr(getattr(module, name), "ahead_of_time") for name in module.EXPORTS)


def compile_ahead(source: str | os.PathLike[str], module: str, target: str | os.PathLike[str]) -> None:
    """Compile kernel module ``module`` (its file ``source``) ahead of time into the extension
    file ``target`` (numba.pycc, for the CPU it runs on), with the source's digest as its
    ``source_digest()``; the file appears whole or not at all. Raises what numba or the C
    compiler raise when this cannot be done."""
    import warnings

    from numba import types
    from numba.core.errors import NumbaPendingDeprecationWarning

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NumbaPendingDeprecationWarning)  # numba.pycc, pending a successor
        from numba.pycc import CC
    spec = importlib.util.spec_from_file_location(module, source)
    if spec is None or spec.loader is None:
        raise ImportError(f"cannot load the kernel module {module!r} from {source}")
    kernels = importlib.util.module_from_spec(spec)
    _COMPILING.append(module)
    try:
        spec.loader.exec_module(kernels)
    finally:
        _COMPILING.remove(module)
    target = Path(target)
    partial = target.with_name(target.name + ".partial")  # linked beside it, then renamed: never half an extension
    cc = CC(extension_name(module).rpartition(".")[2])
    cc.output_dir, cc.output_file = str(target.parent), partial.name
    cc.target_cpu = "host"
    cc.verbose = False
    for name, signature in kernels.EXPORTS.items():
        cc.export(name, signature)(getattr(kernels, name).py_func)
    digest = source_digest(source)
    cc.export("source_digest", types.int64())(lambda: digest)
    target.parent.mkdir(parents=True, exist_ok=True)
    try:
        cc.compile()
        os.replace(partial, target)
    finally:
        partial.unlink(missing_ok=True)
