"""Conjugate directions and the angle between them (paper Section 2.1.2, Eq. 1).

Two tangents ``t1, t2`` are conjugate when ``II(t1, t2) = 0`` (Eq. 1).  With the second
fundamental form held as a world-space tensor ``S`` (``S n = 0``, see
:class:`solver.pq.curvature.SurfaceCurvature`) this reads ``t1^T S t2 = 0``: the conjugate of
``t1`` is the tangent direction orthogonal to ``S t1``, i.e. ``t2 ~ n x (S t1)``.  Asymptotic
directions (``t^T S t = 0``) are self-conjugate; near them the angle ``alpha`` between a
direction and its conjugate is small, which the quality map of Section 2.2 measures.
"""

from __future__ import annotations

import numpy as np

from solver.core.errors import InputError

__all__ = ["conjugate_angle", "conjugate_directions"]


def _rows(a, name: str, shape_tail: tuple[int, ...]) -> np.ndarray:
    arr = np.asarray(a, dtype=np.float64)
    if arr.shape[-len(shape_tail) :] != shape_tail:
        raise InputError(
            f"{name} must have shape (m, {', '.join(map(str, shape_tail))}), got {arr.shape}"
        )
    return arr.reshape((-1,) + shape_tail)


def conjugate_directions(second_form, normals, t1, *, flat_tol: float = 1e-9) -> np.ndarray:
    """The unit tangent ``t2`` conjugate to ``t1`` on every face (Eq. 1).

    Parameters
    ----------
    second_form : (m, 3, 3) array_like
        Second-form tensors ``S`` (symmetric, ``S n = 0``).
    normals : (m, 3) array_like
        Unit normals.
    t1 : (m, 3) array_like
        Given directions; their normal components are removed first.
    flat_tol : float, keyword-only
        Where ``|S t1| <= flat_tol * max_f |S_f|`` (a flat face, or ``t1`` along a direction
        of zero normal curvature with zero twist, such as a ruling of a cylinder) every
        direction is conjugate to ``t1``; there ``t2`` is the tangent orthogonal to ``t1``.

    Returns
    -------
    (m, 3) ndarray
        Unit tangents with ``t1^T S t2 = 0``, oriented so that ``(t1 x t2) . n > 0``.

    Raises
    ------
    InputError
        When a ``t1`` is zero or normal to the surface (no tangent direction), naming the face.
    """
    s = _rows(second_form, "second_form", (3, 3))
    n = _rows(normals, "normals", (3,))
    t = _rows(t1, "t1", (3,))
    if not (s.shape[0] == n.shape[0] == t.shape[0]):
        raise InputError(
            f"second_form, normals and t1 disagree in length: {s.shape[0]}, {n.shape[0]}, {t.shape[0]}"
        )
    n = n / np.linalg.norm(n, axis=1, keepdims=True)
    tt = t - (t * n).sum(1, keepdims=True) * n
    tl = np.linalg.norm(tt, axis=1)
    tiny = ~(tl > 1e-12 * np.maximum(np.linalg.norm(t, axis=1), 1e-300))
    if tiny.any():
        f = int(np.flatnonzero(tiny)[0])
        raise InputError(f"t1 on face {f} is zero or normal to the surface: no tangent direction")
    tt /= tl[:, None]
    st = np.einsum("mij,mj->mi", s, tt)
    st -= (st * n).sum(1, keepdims=True) * n
    t2 = np.cross(n, st)
    norm_s = np.linalg.norm(s, axis=(1, 2))
    ref = float(norm_s.max()) if norm_s.size else 0.0
    lengths = np.linalg.norm(t2, axis=1)
    flat = lengths <= flat_tol * ref
    t2[flat] = np.cross(n[flat], tt[flat])
    t2 /= np.linalg.norm(t2, axis=1, keepdims=True)
    flip = (np.cross(tt, t2) * n).sum(1) < 0
    t2[flip] *= -1.0
    return t2


def conjugate_angle(t1, t2) -> np.ndarray:
    """The angle ``alpha`` in ``[0, pi/2]`` between the lines spanned by ``t1`` and ``t2``.

    Section 2.2 uses ``alpha`` between a direction and its conjugate as the quality of a
    plane family (``alpha = 0`` at asymptotic directions, which are self-conjugate).

    Parameters
    ----------
    t1, t2 : (m, 3) array_like
        Directions (need not be unit).

    Returns
    -------
    (m,) ndarray of radians
    """
    a = _rows(t1, "t1", (3,))
    b = _rows(t2, "t2", (3,))
    if a.shape[0] != b.shape[0]:
        raise InputError(f"t1 and t2 disagree in length: {a.shape[0]} and {b.shape[0]}")
    cross = np.linalg.norm(np.cross(a, b), axis=1)
    dot = np.abs((a * b).sum(1))
    return np.arctan2(cross, dot)
