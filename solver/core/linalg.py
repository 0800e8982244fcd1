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

Two reductions on top (measured on the 2-core machines):

* the face normals of E_PQ are eliminated block by block before the factorisation (a Schur
  complement, :class:`_BlockElimination`): half the unknowns, 10 % less time at 4 × Fig. 22
  size (1.33 against 1.48 s);
* from 150,000 unknowns a factorisation is reused as the preconditioner of conjugate
  gradients on the next matrices (:meth:`SPDSolver.solve`): at 100,000 vertices (300,516
  unknowns after the elimination) a factorisation takes 7–16 s, a preconditioned iteration
  0.2 s, and 6–12 of them solve a later step to the relative residual ``_PCG_RTOL`` = 1e-5.

  That residual is an inexact Gauss–Newton step's forcing term: the step is exact to 1e-5 of
  its size, far below what a Gauss–Newton iteration gains.  On ``bench --case pq100k`` the ten
  iterations' totals agree to seven digits with those of 1e-8 (24 December 2026: 3.3 against
  5.3 s an iteration, median of ten), and a small problem solved both ways takes the same path
  (tests/solver/core/test_linalg.py).  The gradients start from the last step, scaled, which
  saves 1–3 of those iterations in the later steps.
"""

from __future__ import annotations

import ctypes
import os
import zlib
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


_ONE_THREAD = 1_000  # unknowns: below, one PARDISO thread
# METIS's ordering is used when its factorisation needs less than this part of minimum
# degree's work (METIS's factor costs more per Mflop: at 5,631 unknowns 0.28 against 0.25
# GFlop took 44 against 33 ms)
_METIS_GAIN = 0.8
# above this many unknowns minimum degree is used untried (an analysis of the 100,000-quad
# problem's 300,516 unknowns costs seconds, and its planes defeat nested dissection)
_ORDERING_TRIAL = 200_000
_ORDERINGS: dict[tuple[int, int, int], int] = {}  # the ordering chosen per sparsity pattern
_OPENBLAS_QUIET = False  # OpenBLAS is down to one thread in this process


def _quiet_openblas() -> None:
    """One OpenBLAS thread in this process, once it factorises with PARDISO.

    numpy and scipy each bring an OpenBLAS whose threads, after a call, wait busily for the
    next one, on the cores PARDISO's OpenMP threads factorise on.  Every Gauss–Newton
    iteration makes such calls between two factorisations.  Measured on the 2-core machines
    (24 December 2026, Fig. 22 size, alternating runs): a factorisation took 0.10–0.16 s inside
    the optimiser against 0.07 s on its own, and with one OpenBLAS thread 0.07–0.08 s; an
    iteration 0.17–0.21 against 0.11–0.13 s.  The optimiser's dense work is batches of small
    matrices, which OpenBLAS does not split across threads anyway.  Without ``threadpoolctl``
    nothing changes.
    """
    global _OPENBLAS_QUIET
    if _OPENBLAS_QUIET or os.environ.get("PLANARLINES_OPENBLAS_THREADS") == "keep":
        return
    _OPENBLAS_QUIET = True
    try:
        from threadpoolctl import ThreadpoolController
    except ImportError:  # pragma: no cover - an optional speed-up
        return
    ThreadpoolController().select(internal_api="openblas").limit(limits=1)


class _Pardiso:
    """Real symmetric positive definite PARDISO with a reusable analysis (mtype 2)."""

    name = "pardiso"

    def __init__(self, upper: sp.csr_matrix):
        cls = _pardiso_class()
        self._s = cls(mtype=2)
        _quiet_openblas()
        # pypardiso looks for MKL by globbing site-packages at every solver it makes (0.3–0.4 s
        # each, 2 s of a P+PQ+F run at 1,552 vertices): the library it found is named for the
        # next ones (its own environment variable)
        name = getattr(self._s.libmkl, "_name", None)
        if name and "PYPARDISO_MKL_RT" not in os.environ:
            os.environ["PYPARDISO_MKL_RT"] = name
        # our own iparm (zeros are PARDISO's defaults).  The fill-reducing ordering is chosen
        # by the work the analysis predicts for each (:meth:`_analyse`).  Minimum degree
        # against METIS's nested dissection, measured on the 2-core machines: 6 against
        # 12 ms at Fig. 8(b) size, 16 against 28 ms at Fig. 23 size, 0.11 against 0.18 s at
        # Fig. 22 size; at 4 × Fig. 22 size with its 158 planes METIS needs twice the work
        # (41.7 against 20.1 GFlop, 2.8 against 1.4 s): every plane's unknowns couple to a
        # whole row of vertices, which no small separator cuts.  But P+PQ+F's matrix (force
        # densities on every edge, coupled through the equilibrium of every vertex) is the
        # other way: at 1,836 vertices, 9,386 unknowns, minimum degree needs 1.0 GFlop and
        # 71 ms, METIS 0.62 GFlop and 54 ms.
        iparm = self._s.iparm
        iparm[:] = 0
        iparm[0] = 1  # the values below are ours
        iparm[17] = -1  # report the number of non-zeros of the factor
        self.n = upper.shape[0]
        self.ordering_work: dict[int, int] = {}  # Mflop per ordering, from the analysis
        self._ia = (upper.indptr + 1).astype(np.int32)
        self._ja = (upper.indices + 1).astype(np.int32)
        self._analysed = False

    def _set_threads(self) -> None:
        """One PARDISO thread below :data:`_ONE_THREAD` unknowns (MKL's thread-local setting).

        Measured on the 2-core machines before numpy's OpenBLAS was held to one thread
        (:func:`_quiet_openblas`), one thread was faster up to 10,000 unknowns: 31 against
        66 ms per iteration at Fig. 8(b) size, 44 against 69 ms at Fig. 23 size.  With OpenBLAS
        quiet two threads are not slower there and faster above (25 December 2026, bench
        medians of 5: Fig. 8(b) 19–27 against 26 ms per iteration, Fig. 23 28 against 35 ms;
        P+PQ+F's factorisations on their own: 1,518 unknowns 3.5 against 4.6 ms, 9,386
        unknowns 42 against 54 ms; the ellipse vault cut to its walls at 40 planes, 33–38
        against 39–43 s).  ``PLANARLINES_PARDISO_THREADS`` overrides it (0 = MKL's default).
        """
        env = os.environ.get("PLANARLINES_PARDISO_THREADS")
        threads = int(env) if env else (1 if self.n < _ONE_THREAD else 0)
        fn = getattr(self._s.libmkl, "MKL_Set_Num_Threads_Local", None)
        if fn is not None and threads > 0:
            fn(ctypes.c_int(threads))
        elif fn is not None:
            fn(ctypes.c_int(0))

    def _call(self, phase: int, data: np.ndarray, b: np.ndarray) -> np.ndarray:
        s = self._s
        nrhs = 1 if b.ndim == 1 else b.shape[1]
        b = np.asfortranarray(b)  # PARDISO reads the right-hand sides column by column
        x = np.zeros_like(b, order="F")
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
            ctypes.byref(ctypes.c_int32(nrhs)),
            s.iparm.ctypes.data_as(i32),
            ctypes.byref(ctypes.c_int32(0)),
            b.ctypes.data_as(f64),
            x.ctypes.data_as(f64),
            ctypes.byref(err),
        )
        if err.value != 0:
            raise np.linalg.LinAlgError(f"PARDISO error {err.value}")
        return x

    def factor(self, data: np.ndarray) -> None:
        self._data = np.ascontiguousarray(data, dtype=np.float64)
        b = np.zeros(self.n)
        self._set_threads()  # thread-local in MKL: set it in the thread that solves
        if not self._analysed:
            self._analyse(b)
            self._analysed = True
        self._call(22, self._data, b)

    def _analyse(self, b: np.ndarray) -> None:
        """The symbolic analysis (phase 11) with the ordering of least predicted work.

        METIS (iparm 2 = 2) and minimum degree (0) are both analysed; METIS is kept when its
        factorisation needs under :data:`_METIS_GAIN` of minimum degree's floating point
        operations (iparm 19, reported by the analysis), and then analysed again.  The choice
        is remembered for the sparsity pattern (a run's passes make solvers of one pattern
        each time).  Above :data:`_ORDERING_TRIAL` unknowns minimum degree is used untried.
        ``PLANARLINES_PARDISO_ORDERING`` (0 or 2) sets the ordering instead.
        """
        iparm = self._s.iparm
        given = os.environ.get("PLANARLINES_PARDISO_ORDERING")
        if given is not None or self.n > _ORDERING_TRIAL:
            iparm[1] = int(given) if given is not None else 0
            self._call(11, self._data, b)
            return
        key = (self.n, zlib.crc32(self._ia.tobytes()), zlib.crc32(self._ja.tobytes()))
        if key in _ORDERINGS:  # the same pattern as a solver before (the optimiser's passes)
            iparm[1] = _ORDERINGS[key]
            self._call(11, self._data, b)
            return
        work = {}
        for ordering in (2, 0):  # minimum degree last: it is kept more often
            iparm[1] = ordering
            iparm[18] = -1  # report the factorisation's Mflop
            self._call(11, self._data, b)
            work[ordering] = int(iparm[18])
        self.ordering_work = work
        if work[2] < _METIS_GAIN * work[0]:
            iparm[1] = 2
            self._call(11, self._data, b)
        if len(_ORDERINGS) >= 64:
            _ORDERINGS.clear()
        _ORDERINGS[key] = int(iparm[1])

    def apply(self, b: np.ndarray) -> np.ndarray:
        """Solve with the last factor (forward and back substitution)."""
        self._set_threads()
        return self._call(33, self._data, np.asarray(b, dtype=np.float64))

    def solve(self, data: np.ndarray, b: np.ndarray) -> np.ndarray:
        self.factor(data)
        return self.apply(b)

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

    def factor(self, data: np.ndarray) -> None:
        up = sp.csr_matrix(
            (data, self._template.indices, self._template.indptr), shape=self._template.shape
        )
        full = (up + sp.triu(up, k=1).T).tocsc()
        self._lu = spla.splu(
            full, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True}
        )

    def apply(self, b: np.ndarray) -> np.ndarray:
        return self._lu.solve(np.asarray(b, dtype=np.float64))

    def solve(self, data: np.ndarray, b: np.ndarray) -> np.ndarray:
        self.factor(data)
        return self.apply(b)

    def free(self) -> None:
        pass


_BACKENDS = {"pardiso": _Pardiso, "scipy": _Scipy}


class _BlockElimination:
    """The Schur complement of independent small diagonal blocks of an SPD matrix.

    With the variables split into blocks ``E`` (rows of ``blocks``, each coupled in ``A`` only
    to itself and to the other variables ``K``) and the rest::

        A = [[A_KK, B ], [Bᵀ, N]],   N block diagonal,
        S = A_KK − B N⁻¹ Bᵀ,   S x_K = b_K − B N⁻¹ b_E,   x_E = N⁻¹ (b_E − Bᵀ x_K).

    The face normals of E_PQ are such blocks (3 × 3, coupled to their face's vertices only):
    eliminating them halves the unknowns of a P+PQ system and a third of its factorisation work
    (1.8 against 2.5 GFlop at Fig. 22 size).  Everything here is index arithmetic fixed by the
    pattern; a solve is a batched 3 × 3 inverse, gathers and one ``bincount``.
    """

    def __init__(self, upper: sp.csr_matrix, blocks: np.ndarray):
        n = upper.shape[0]
        blocks = np.asarray(blocks, np.int64)
        m, bs = blocks.shape
        coo = upper.tocoo()
        r, c = coo.row.astype(np.int64), coo.col.astype(np.int64)
        pos = np.arange(r.size)
        blk = -np.ones(n, np.int64)
        blk[blocks.ravel()] = np.repeat(np.arange(m), bs)
        slot = np.zeros(n, np.int64)
        slot[blocks.ravel()] = np.tile(np.arange(bs), m)
        kept = np.flatnonzero(blk < 0)
        kmap = -np.ones(n, np.int64)
        kmap[kept] = np.arange(kept.size)
        br, bc = blk[r], blk[c]
        if np.any((br >= 0) & (bc >= 0) & (br != bc)):
            raise ValueError("the blocks to eliminate are coupled to each other")
        self.n, self.m, self.bs, self.zero = n, m, bs, r.size  # data[zero] is an appended 0
        self.blocks, self.kept = blocks, kept
        # N: (m, bs, bs) gathers from the upper triangle, symmetric
        nidx = np.full((m, bs, bs), self.zero, np.int64)
        inn = (br >= 0) & (br == bc)
        nidx[br[inn], slot[r[inn]], slot[c[inn]]] = pos[inn]
        nidx[br[inn], slot[c[inn]], slot[r[inn]]] = pos[inn]
        self.nidx = nidx
        # B entries: (block, slot in block, kept variable, data position)
        mixed = (br >= 0) != (bc >= 0)
        eb = np.where(br >= 0, br, bc)[mixed]
        ev = np.where(br >= 0, r, c)[mixed]
        ek = kmap[np.where(br >= 0, c, r)[mixed]]
        ep = pos[mixed]
        # the kept variables of each block, sorted: local column of each entry
        key = eb * kept.size + ek
        ukey, inv = np.unique(key, return_inverse=True)
        ublk, ucol = ukey // max(kept.size, 1), ukey % max(kept.size, 1)
        counts = np.bincount(ublk, minlength=m)
        first = np.concatenate([[0], np.cumsum(counts)[:-1]])
        local = np.arange(ukey.size) - first[ublk]
        # S pattern: kept-kept entries of A, and every pair of kept variables sharing a block
        kk = (br < 0) & (bc < 0)
        sr, sc = kmap[r[kk]], kmap[c[kk]]
        self.groups = []  # (block ids, (g, bs, c) B gathers, (g, c) kept columns, pairs)
        pair_keys = []
        for cnt in np.unique(counts):
            ids = np.flatnonzero(counts == cnt)
            where = -np.ones(m, np.int64)
            where[ids] = np.arange(ids.size)
            bidx = np.full((ids.size, bs, cnt), self.zero, np.int64)
            cols = np.zeros((ids.size, cnt), np.int64)
            sel = where[eb] >= 0
            bidx[where[eb[sel]], slot[ev[sel]], local[inv[sel]]] = ep[sel]
            usel = where[ublk] >= 0
            cols[where[ublk[usel]], local[usel]] = ucol[usel]
            ia, ib = np.triu_indices(int(cnt))
            lo = np.minimum(cols[:, ia], cols[:, ib])
            hi = np.maximum(cols[:, ia], cols[:, ib])
            pair_keys.append((lo * kept.size + hi).ravel())
            self.groups.append((ids, bidx, cols, ia, ib))
        nk = kept.size
        diag = np.arange(nk)
        keys = np.concatenate(
            [np.minimum(sr, sc) * nk + np.maximum(sr, sc), diag * nk + diag, *pair_keys]
        )
        ua, ainv = np.unique(keys, return_inverse=True)
        self.s_nnz = ua.size
        self.kk_pos, self.kk_target = pos[kk], ainv[: sr.size]
        self.pair_targets = []
        at = sr.size + nk
        for pk in pair_keys:
            self.pair_targets.append(ainv[at : at + pk.size])
            at += pk.size
        s_rows = ua // nk
        indptr = np.concatenate([[0], np.cumsum(np.bincount(s_rows, minlength=nk))])
        self.upper = sp.csr_matrix((np.zeros(ua.size), ua % nk, indptr), shape=(nk, nk))
        self.upper.has_sorted_indices = True

    def prepare(self, data: np.ndarray):
        """(S data, the matrix side of the elimination) for the matrix with ``data``."""
        d = np.append(np.asarray(data, np.float64), 0.0)
        ninv = np.linalg.inv(d[self.nidx])  # (m, bs, bs)
        s_vals = [d[self.kk_pos]]
        s_idx = [self.kk_target]
        gathered: list[np.ndarray | None] = []
        for (ids, bidx, cols, ia, ib), target in zip(self.groups, self.pair_targets, strict=True):
            if cols.shape[1] == 0:
                gathered.append(None)
                continue
            bmat = d[bidx]  # (g, bs, c)
            prod = bmat.transpose(0, 2, 1) @ (ninv[ids] @ bmat)  # Bᵀ N⁻¹ B: (g, c, c)
            s_vals.append(-prod[:, ia, ib].ravel())
            s_idx.append(target)
            gathered.append(bmat)
        s_data = np.bincount(
            np.concatenate(s_idx), weights=np.concatenate(s_vals), minlength=self.s_nnz
        )
        return s_data, (ninv, gathered)

    def reduce_rhs(self, state, b: np.ndarray) -> np.ndarray:
        """b_K − B N⁻¹ b_E, (n_kept, nrhs)."""
        ninv, gathered = state
        b2 = b.reshape(self.n, -1)
        y = ninv @ b2[self.blocks]  # N⁻¹ b_E: (m, bs, nrhs)
        rk = b2[self.kept].copy()
        for (ids, _, cols, _, _), bmat in zip(self.groups, gathered, strict=True):
            if bmat is None:
                continue
            contrib = bmat.transpose(0, 2, 1) @ y[ids]  # Bᵀ N⁻¹ b_E: (g, c, nrhs)
            for k in range(rk.shape[1]):
                rk[:, k] -= np.bincount(
                    cols.ravel(), weights=contrib[:, :, k].ravel(), minlength=rk.shape[0]
                )
        return rk

    def recover(self, state, xk: np.ndarray, b: np.ndarray) -> np.ndarray:
        """x from x_K: x_E = N⁻¹ (b_E − Bᵀ x_K), in the shape of ``b``."""
        ninv, gathered = state
        b2 = b.reshape(self.n, -1)
        xk = xk.reshape(self.kept.size, -1)
        x = np.zeros_like(b2, dtype=np.float64)
        x[self.kept] = xk
        rhs_e = b2[self.blocks].astype(np.float64)  # (m, bs, nrhs)
        for (ids, _, cols, _, _), bmat in zip(self.groups, gathered, strict=True):
            if bmat is not None:
                rhs_e[ids] -= bmat @ xk[cols]  # (g, bs, c) @ (g, c, nrhs)
        x[self.blocks] = ninv @ rhs_e
        return x.reshape(b.shape)


_REUSE = 150_000  # unknowns of the factorised system: from here a factor is reused (PCG)
_PCG_RTOL = 1e-5  # relative residual of a step solved with an earlier factor
_PCG_MAX = 40  # iterations before a fresh factorisation is cheaper


class SPDSolver:
    """Solve ``A x = b`` repeatedly for SPD matrices ``A`` with one fixed upper-triangle pattern.

    Large systems reuse a factorisation: a factor of an earlier matrix of the sequence is the
    preconditioner of conjugate gradients on the new one, to a relative residual of
    ``_PCG_RTOL``.  A Gauss–Newton sequence changes its matrix slowly: at Fig. 22 size 18–24
    iterations reach 1e-10 five iterations after the factorisation, while a factorisation
    costs 15 to 50 of them (more the larger the system).
    When conjugate gradients would not get there within ``_PCG_MAX`` iterations (judged from
    their rate after a few), the matrix is factorised afresh.  Below ``_REUSE`` unknowns
    every solve factorises.

    Parameters
    ----------
    upper_pattern : scipy.sparse.csr_matrix
        The upper triangle (diagonal included) of ``A``, sorted indices; its ``data`` is ignored.
    backend : str, optional
        ``"pardiso"``, ``"scipy"`` or ``"auto"`` (the best available; the
        environment variable ``PLANARLINES_LINEAR_SOLVER`` overrides it).
    blocks : (m, k) int array, optional
        Unknowns eliminated first, block by block (see :class:`_BlockElimination`); blocks
        coupled to each other are not eliminated.
    reuse : bool, optional
        Reuse factorisations (default: from ``_REUSE`` unknowns on).
    """

    def __init__(
        self, upper_pattern: sp.csr_matrix, *, backend: str = "auto", blocks=None, reuse=None
    ) -> None:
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
        self._elim: _BlockElimination | None = None
        if blocks is not None and np.size(blocks):
            try:
                self._elim = _BlockElimination(upper_pattern, blocks)
            except ValueError:  # coupled blocks: solve the whole system
                self._elim = None
        inner = upper_pattern if self._elim is None else self._elim.upper
        self._impl: Any = _BACKENDS[choice](inner)
        self._fallback: _Scipy | None = None
        self._pattern = upper_pattern
        self.backend = choice
        self.reuse = inner.shape[0] >= _REUSE if reuse is None else bool(reuse)
        self._inner = inner
        self._factored = False
        self._last_x: np.ndarray | None = None  # the last solution (conjugate gradients' start)
        self.factorizations = 0
        self.pcg_iterations = 0
        if self.reuse:
            # the strict lower triangle as a gather of the upper's data, found once (the
            # conjugate gradients multiply by the whole matrix)
            rows = np.repeat(np.arange(inner.shape[0]), np.diff(inner.indptr))
            strict = np.flatnonzero(rows != inner.indices)
            lower = sp.coo_matrix(
                (strict + 1.0, (inner.indices[strict], rows[strict])), shape=inner.shape
            ).tocsr()
            lower.sort_indices()
            self._lower = (lower.indices, lower.indptr, lower.data.astype(np.int64) - 1)

    def invalidate(self) -> None:
        """The next solve factorises (the matrix changed more than a step's worth)."""
        self._factored = False

    def _pcg(self, data: np.ndarray, b: np.ndarray) -> np.ndarray | None:
        """Conjugate gradients on the (inner) system with ``data``, preconditioned by the
        current factor; None when they would not reach ``_PCG_RTOL`` in ``_PCG_MAX``
        iterations."""
        p0 = self._inner
        up = sp.csr_matrix((data, p0.indices, p0.indptr), shape=p0.shape)
        indices, indptr, gather = self._lower
        low = sp.csr_matrix((data[gather], indices, indptr), shape=p0.shape)

        def matvec(v: np.ndarray) -> np.ndarray:
            return up @ v + low @ v

        b_norm = float(np.linalg.norm(b))
        if b_norm == 0.0:
            return np.zeros_like(b)
        x = np.zeros_like(b)
        r = b.copy()
        last = self._last_x
        if last is not None and last.shape == b.shape:
            # the last step, scaled to the best multiple in the new matrix's norm: successive
            # Gauss–Newton steps point alike, and this saved 1–3 of 8–12 iterations at pq100k
            a_last = matvec(last)
            curvature = float(last @ a_last)
            scale = float(last @ b) / curvature if curvature > 0 else 0.0
            if np.isfinite(scale) and scale > 0.0:
                x = scale * last
                r = b - scale * a_last
        z = self._impl.apply(r)
        p = z.copy()
        rz = float(r @ z)
        for k in range(1, _PCG_MAX + 1):
            ap = matvec(p)
            pap = float(p @ ap)
            if not (pap > 0 and np.isfinite(pap)):
                return None
            alpha = rz / pap
            x += alpha * p
            r -= alpha * ap
            self.pcg_iterations += 1
            rel = float(np.linalg.norm(r)) / b_norm
            if rel <= _PCG_RTOL:
                return x
            # judged by the mean rate so far: past _PCG_MAX, factorising is cheaper
            if k >= 4 and (rel >= 1.0 or k * np.log(_PCG_RTOL) / np.log(rel) > 1.5 * _PCG_MAX):
                return None
            z = self._impl.apply(r)
            rz_new = float(r @ z)
            p = z + (rz_new / rz) * p
            rz = rz_new
        return None

    def solve(self, data: np.ndarray, b: np.ndarray) -> np.ndarray:
        data = np.asarray(data, dtype=np.float64)
        b = np.asarray(b, dtype=np.float64)
        try:
            if self._elim is None:
                inner_data, rhs, state = data, b, None
            else:
                inner_data, state = self._elim.prepare(data)
                rhs = self._elim.reduce_rhs(state, b)
                rhs = rhs if b.ndim > 1 else rhs[:, 0]
            xk = None
            if self.reuse and self._factored and b.ndim == 1:
                xk = self._pcg(inner_data, rhs)
            if xk is None:
                self._impl.factor(inner_data)
                self._factored = True
                self.factorizations += 1
                xk = self._impl.apply(rhs)
            if self.reuse and b.ndim == 1:
                self._last_x = np.array(xk, dtype=np.float64, copy=True)
            x = xk if self._elim is None else self._elim.recover(state, xk, b)
        except (np.linalg.LinAlgError, RuntimeError):
            x = None
        if x is None or not np.all(np.isfinite(x)):
            # a numerically indefinite matrix (tiny damping and a rank-deficient J): fall back
            self._factored = False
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
