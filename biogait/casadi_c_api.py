"""Calling a function of CasADi's generated C API through ctypes, with nothing but the
standard library: the OpenSim worker, which may not import casadi, uses it too."""

from __future__ import annotations

import ctypes


def bind_casadi_symbol(library: ctypes.CDLL, symbol: str):
    """A function of CasADi's C API in a loaded ``library``, ready to call as
    ``function(arg, res, iw, w, 0)``: (function, arg, res, iw, w), the pointer arrays and
    work vectors sized by ``<symbol>_work``."""
    sizes = [ctypes.c_longlong() for _ in range(4)]
    if getattr(library, f"{symbol}_work")(*[ctypes.byref(size) for size in sizes]) != 0:
        raise RuntimeError(f"{symbol}_work failed")
    n_arg, n_res, n_iw, n_w = (size.value for size in sizes)
    function = getattr(library, symbol)
    function.restype = ctypes.c_int
    return (
        function,
        (ctypes.POINTER(ctypes.c_double) * max(n_arg, 1))(),
        (ctypes.POINTER(ctypes.c_double) * max(n_res, 1))(),
        (ctypes.c_longlong * max(n_iw, 1))(),
        (ctypes.c_double * max(n_w, 1))(),
    )
