"""Sparse symmetric positive definite solves for the Gauss–Newton step.

The normal equations ``(JᵀJ + μI) δ = −Jᵀr`` keep the same sparsity pattern from one iteration
to the next, so the symbolic analysis (fill-reducing ordering and elimination tree) is done once
and only the numeric factorisation is repeated.  Backends, best first:

``pardiso``  Intel MKL PARDISO through ``pypardiso`` (real SPD, upper triangle, phase 11 once,
             then phase 23 per solve);
``scipy``    SuperLU from scipy (symmetric mode, minimum-degree ordering of AᵀA + A): works
             everywhere, about 5 times slower at Fig. 22 size.

CHOLMOD (scikit-sparse) was measured by an earlier probe at 1.0 s per iteration at Fig. 22 size
against 0.4 s for PARDISO when both rebuild everything; with the analysis reused PARDISO is
well under the target, so CHOLMOD is not used.
"""

from __future__ import annotations

import ctypes
import os
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

__all__ = ["SPDSolver", "available_backends"]


def _pardiso_class():
    try:
        import pypardiso  # noqa: F401
        from pypardiso.pardiso_wrapper import PyPardisoSolver
    except Exception:  # pragma: no cover - depends on the machine
        return None
    return PyPardisoSolver


def available_backends() -> list[str]:
    out = []
    if _pardiso_class() is not None:
        out.append("pardiso")
    out.append("scipy")
    return out


_SMALL = 100_000  # unknowns: below, one thread and minimum-degree ordering


class _Pardiso:
    """Real symmetric positive definite PARDISO with a reusable analysis (mtype 2)."""

    name = "pardiso"

    def __init__(self, upper: sp.csr_matrix):
        cls = _pardiso_class()
        self._s = cls(mtype=2)
        # our own iparm (zeros are PARDISO's defaults): below _SMALL unknowns minimum-degree
        # ordering instead of the default nested dissection.  Measured on the 2-core machines,
        # the numeric factorisation then takes half the time: 6 against 12 ms at Fig. 8(b) size,
        # 16 against 28 ms at Fig. 23 size, 0.11 against 0.18 s at Fig. 22 size.
        iparm = self._s.iparm
        iparm[:] = 0
        iparm[0] = 1  # the values below are ours
        # 0 minimum degree, 2 METIS nested dissection; METIS wins on large systems (0.84 against
        # 0.92 s per iteration at 4 x Fig. 22 size, with two threads)
        default_order = "0" if upper.shape[0] < _SMALL else "2"
        iparm[1] = int(os.environ.get("PLANARLINES_PARDISO_ORDERING", default_order))
        iparm[17] = -1  # report the number of non-zeros of the factor
        self.n = upper.shape[0]
        self._ia = (upper.indptr + 1).astype(np.int32)
        self._ja = (upper.indices + 1).astype(np.int32)
        self._analysed = False

    def _set_threads(self) -> None:
        """One PARDISO thread below 100,000 unknowns (MKL's thread-local setting).

        Measured on the 2-core machines: 31 ms against 66 ms per iteration at Fig. 8(b) size,
        44 against 69 ms at Fig. 23 size, equal at Fig. 22 size; the threads only pay off for
        larger systems.  ``PLANARLINES_PARDISO_THREADS`` overrides it (0 = MKL's default).
        """
        env = os.environ.get("PLANARLINES_PARDISO_THREADS")
        threads = int(env) if env else (1 if self.n < _SMALL else 0)
        fn = getattr(self._s.libmkl, "MKL_Set_Num_Threads_Local", None)
        if fn is not None and threads > 0:
            fn(ctypes.c_int(threads))
        elif fn is not None:
            fn(ctypes.c_int(0))

    def _call(self, phase: int, data: np.ndarray, b: np.ndarray) -> np.ndarray:
        s = self._s
        x = np.zeros_like(b)
        err = ctypes.c_int32(0)
        i32 = ctypes.POINTER(ctypes.c_int32)
        f64 = ctypes.POINTER(ctypes.c_double)
        s._mkl_pardiso(
            s.pt.ctypes.data_as(ctypes.POINTER(s._pt_type[0])),
            ctypes.byref(ctypes.c_int32(1)),
            ctypes.byref(ctypes.c_int32(1)),
            ctypes.byref(ctypes.c_int32(2)),
            ctypes.byref(ctypes.c_int32(phase)),
            ctypes.byref(ctypes.c_int32(self.n)),
            data.ctypes.data_as(f64),
            self._ia.ctypes.data_as(i32),
            self._ja.ctypes.data_as(i32),
            s.perm.ctypes.data_as(i32),
            ctypes.byref(ctypes.c_int32(1)),
            s.iparm.ctypes.data_as(i32),
            ctypes.byref(ctypes.c_int32(0)),
            b.ctypes.data_as(f64),
            x.ctypes.data_as(f64),
            ctypes.byref(err),
        )
        if err.value != 0:
            raise np.linalg.LinAlgError(f"PARDISO error {err.value}")
        return x

    def solve(self, data: np.ndarray, b: np.ndarray) -> np.ndarray:
        data = np.ascontiguousarray(data, dtype=np.float64)
        b = np.ascontiguousarray(b, dtype=np.float64)
        self._set_threads()  # thread-local in MKL: set it in the thread that solves
        if not self._analysed:
            self._call(11, data, b)
            self._analysed = True
        return self._call(23, data, b)

    def free(self) -> None:
        if self._analysed:
            try:
                self._call(-1, np.zeros(len(self._ja)), np.zeros(self.n))
            except Exception:  # pragma: no cover
                pass
            self._analysed = False


class _Scipy:
    name = "scipy"

    def __init__(self, upper: sp.csr_matrix):
        self._template = upper

    def solve(self, data: np.ndarray, b: np.ndarray) -> np.ndarray:
        up = sp.csr_matrix(
            (data, self._template.indices, self._template.indptr), shape=self._template.shape
        )
        full = (up + sp.triu(up, k=1).T).tocsc()
        lu = spla.splu(
            full, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True}
        )
        return lu.solve(b)

    def free(self) -> None:
        pass


_BACKENDS = {"pardiso": _Pardiso, "scipy": _Scipy}


class SPDSolver:
    """Solve ``A x = b`` repeatedly for SPD matrices ``A`` with one fixed upper-triangle pattern.

    Parameters
    ----------
    upper_pattern : scipy.sparse.csr_matrix
        The upper triangle (diagonal included) of ``A``, sorted indices; its ``data`` is ignored.
    backend : str, optional
        ``"pardiso"``, ``"scipy"`` or ``"auto"`` (the best available; the
        environment variable ``PLANARLINES_LINEAR_SOLVER`` overrides it).
    """

    def __init__(self, upper_pattern: sp.csr_matrix, *, backend: str = "auto"):
        choice = backend
        if choice == "auto":
            choice = os.environ.get("PLANARLINES_LINEAR_SOLVER", "auto")
        if choice == "auto":
            choice = available_backends()[0]
        if choice not in _BACKENDS:
            raise ValueError(
                f"unknown linear solver backend {backend!r}; choose from {sorted(_BACKENDS)}"
            )
        if choice not in available_backends():
            raise ValueError(f"linear solver backend {choice!r} is not installed here")
        self._impl: Any = _BACKENDS[choice](upper_pattern)
        self._fallback: _Scipy | None = None
        self._pattern = upper_pattern
        self.backend = choice

    def solve(self, data: np.ndarray, b: np.ndarray) -> np.ndarray:
        try:
            x = self._impl.solve(data, b)
        except (np.linalg.LinAlgError, RuntimeError):
            x = None
        if x is None or not np.all(np.isfinite(x)):
            # a numerically indefinite matrix (tiny damping and a rank-deficient J): fall back
            if self._fallback is None:
                self._fallback = _Scipy(self._pattern)
            x = self._fallback.solve(data, b)
        return x

    def close(self) -> None:
        self._impl.free()

    def __del__(self):  # pragma: no cover - release MKL memory
        try:
            self.close()
        except Exception:
            pass
