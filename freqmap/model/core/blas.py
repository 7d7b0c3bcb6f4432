"""One OpenBLAS thread for the small dense solves (:class:`single_thread_blas`).

The model's matrices are ~100 x 100; multi-threaded OpenBLAS on a shared 2-core machine made the eigen
solve 30x slower (measured 44 ms against 1.3 ms). The solves therefore run with one BLAS thread, and the
previous thread count is restored afterwards.
"""

from __future__ import annotations

import ctypes
import glob
import os

import numpy as np
import scipy

__all__ = ["single_thread_blas"]


def _openblas_handles() -> list:
    """(get_num_threads, set_num_threads) of every OpenBLAS that numpy's and scipy's wheels bundle."""
    out = []
    for pkg in (np, scipy):
        libdir = os.path.join(os.path.dirname(os.path.dirname(pkg.__file__)), pkg.__name__ + ".libs")
        for path in glob.glob(os.path.join(libdir, "*openblas*.so*")):
            try:
                lib = ctypes.CDLL(path)
            except OSError:
                continue
            for suffix in ("64_", ""):
                get = getattr(lib, f"scipy_openblas_get_num_threads{suffix}", None)
                set_ = getattr(lib, f"scipy_openblas_set_num_threads{suffix}", None)
                if get is not None and set_ is not None:
                    set_.argtypes = [ctypes.c_int]
                    out.append((get, set_))
                    break
    return out


_BLAS = None
_BLAS_DEPTH = 0


class single_thread_blas:
    """Context manager: run with one OpenBLAS thread (numpy's and scipy's), restore the count on exit.

    Nested uses (the per-point functions inside a sweep's or benchmark's loop) only count the depth.
    """

    def __init__(self) -> None:
        self._old: list[int] = []

    def __enter__(self) -> single_thread_blas:
        global _BLAS, _BLAS_DEPTH
        if _BLAS_DEPTH == 0:
            if _BLAS is None:
                try:
                    _BLAS = _openblas_handles()
                except Exception:  # pragma: no cover - unusual BLAS builds: just run multi-threaded
                    _BLAS = []
            self._old = [get() for get, _ in _BLAS]
            for _, set_ in _BLAS:
                set_(1)
        _BLAS_DEPTH += 1
        return self

    def __exit__(self, *exc) -> bool:
        global _BLAS_DEPTH
        _BLAS_DEPTH -= 1
        if _BLAS_DEPTH == 0:
            for (_, set_), n in zip(_BLAS, self._old, strict=True):
                set_(n)
        return False
