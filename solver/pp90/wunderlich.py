r"""Wunderlich surfaces: surfaces with parabolas as curves of steepest descent (Section 4.1).

Construction (Eqs. 5–6, Fig. 15)
--------------------------------
Write points of the base plane ``z = 0`` as complex numbers ``ζ = x + i y`` measured from the
chosen origin.  The base curve ``c(v)`` is mapped by the inverse of the conformal map
``γ: ζ* ↦ ζ = ζ*²`` to ``c*(v) = √c(v)``.  Through ``c*`` passes the developable surface
``Φ*`` of constant slope 1 whose rulings have the normals of ``c*`` as their top view (the
paper's formula after Eq. 6): with the unit tangent ``τ* = ċ*/|ċ*|`` and the unit normal
``n* = i τ*`` (rotated by +90°),

    ζ*(u, v) = c*(v) + s u n*(v),    z*(u, v) = u,                                     (A)

with ``s = ±1`` the side.  The tangent plane of Φ* along a ruling is spanned by the horizontal
``τ*`` and the ruling direction ``(s n*, 1)``, which rises at 45°: Φ* is the envelope of the
planes T(v) of Section 4.1 and its rulings are its curves of steepest descent.  Its ``v``-lines
``u = const`` are the offsets of ``c*`` at distance ``u`` in the planes ``z* = u``, and they cross
the rulings at right angles, in space and in the top view.

Map (6), ``(x*, y*, z*) ↦ (x*² − y*², 2 x* y*, a0 z*² + a1 z*)``, i.e. ``ζ = ζ*²`` and
``z = a0 u² + a1 u``, gives the Wunderlich surface Φ through ``c`` (at ``u = 0``).  Expanding (A):

    ζ(u, v) = c + 2 s u c* n* + u² n*²,    z(u, v) = a1 u + a0 u²,

so every ``u``-line (``v`` fixed) is ``x(u) = A + B u + C u²`` with

    A = (c, 0),    B = (2 s c* n*, a1),    C = (n*², a0)

(complex numbers standing for their real and imaginary parts): a parabola in the plane through
``A`` spanned by ``B`` and ``C``, normal ``B × C``.  Every ``v``-line lies in the horizontal plane
``z = a0 u² + a1 u``.  The top view of ``x_v`` is ``γ'(ζ*) ζ*_v`` and that of ``x_u`` is
``γ'(ζ*) ζ*_u``; γ is conformal, so they stay orthogonal, and ``z_v = 0``, hence
``x_u · x_v = 0``: the ``u``-lines cross the contour lines at right angles, i.e. their top views
follow the gradient of the height — they are the curves of steepest descent, and they are
parabolas.  So the two families are orthogonal and both planar: a smooth PP+90° net.

Branches.  With ``c* = |c|^{1/2} e^{iθ/2}`` one finds ``τ* = τ_c c̄*/|c*|`` (``τ_c`` the unit
tangent of ``c``), hence ``c* n* = i |c|^{1/2} τ_c`` and ``n*² = −τ_c² c̄/|c|``: the surface does
not depend on the branch of the square root, as long as the branch is continuous along the
curve (``−c*`` gives the point reflection of Φ*, which γ maps to the same Φ).  We take the
principal branch at the first point and continue it along the curve; the origin must not lie on
the curve and the curve must not wind around it (checked).

Where the surface breaks down.  The top view of ``(u, v) ↦ ζ`` has Jacobian
``|2ζ*|² |ċ*| (1 − s u κ*)``: it folds where the rulings of Φ* converge (``u = 1/(s κ*)``, the
evolute of ``c*``, κ* its signed curvature) and is singular where a ruling passes through the
branch point ``ζ* = 0``.  Discretely, midline angles degrade sharply as either is approached
(/work/shared/NOTES.md), so the automatic range stops at a fraction of the first of them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.optimize import minimize_scalar

from solver.core.angles import midline_angles
from solver.core.errors import InputError
from solver.core.mesh import QuadMesh
from solver.core.planes import PlaneFamily

__all__ = [
    "WunderlichReport",
    "WunderlichResult",
    "base_curve",
    "wunderlich_mesh",
    "wunderlich_surface",
]


# ---------------------------------------------------------------------------------- base curve
def _curve_points(points) -> np.ndarray:
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] not in (2, 3):
        raise InputError(f"curve points must have shape (k, 2) or (k, 3), got {p.shape}")
    if not np.isfinite(p).all():
        raise InputError("curve points must be finite")
    if p.shape[1] == 3:
        scale = max(1.0, float(np.abs(p[:, :2]).max()))
        if np.abs(p[:, 2]).max() > 1e-9 * scale:
            k = int(np.argmax(np.abs(p[:, 2])))
            raise InputError(f"the base curve must lie in z = 0; point {k} has z = {p[k, 2]:.6g}")
        p = p[:, :2]
    return p


class _Curve:
    """A planar curve: a cubic spline through points (natural or periodic, chord-length
    parameter) or the polyline itself; evaluated at points equally spaced in arc length."""

    def __init__(self, points, *, closed: bool, smooth: bool):
        p = _curve_points(points)
        if closed and p.shape[0] >= 2 and np.allclose(p[0], p[-1]):
            p = p[:-1]  # the closing point repeated
        need = 3 if closed else 2
        if p.shape[0] < need:
            raise InputError(
                f"a {'closed' if closed else 'open'} base curve needs at least {need} points"
            )
        q = np.vstack([p, p[:1]]) if closed else p
        seg = np.linalg.norm(np.diff(q, axis=0), axis=1)
        size = float(np.linalg.norm(p.max(axis=0) - p.min(axis=0)))
        if (seg <= 1e-12 * max(size, 1e-300)).any():
            k = int(np.flatnonzero(seg <= 1e-12 * max(size, 1e-300))[0])
            raise InputError(f"base curve points {k} and {(k + 1) % p.shape[0]} coincide")
        self.closed, self.smooth, self.size = closed, smooth, size
        self.knots = np.concatenate([[0.0], np.cumsum(seg)])
        self.q = q
        if smooth:
            self.spline = CubicSpline(self.knots, q, bc_type="periodic" if closed else "natural")
        self.length_dense, self.param_dense = self._arc_table()

    def _arc_table(self):
        if not self.smooth:
            return self.knots, self.knots
        per = 64
        t = np.concatenate(
            [
                np.linspace(a, b, per, endpoint=False)
                for a, b in zip(self.knots[:-1], self.knots[1:], strict=True)
            ]
            + [self.knots[-1:]]
        )
        d = self.spline(t, 1)
        speed = np.linalg.norm(d, axis=1)
        arc = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(t))])
        return arc, t

    def distance_to(self, point, n_probe: int) -> float:
        """Distance from a point to the spline: the nearest of ``n_probe`` samples, refined by a
        bounded scalar minimisation of ``|c(t) − point|`` around it."""
        s = np.linspace(0.0, self.length, n_probe)
        t = np.interp(s, self.length_dense, self.param_dense)
        d = np.linalg.norm(self.spline(t) - point, axis=1)
        k = int(np.argmin(d))
        lo, hi = t[max(k - 1, 0)], t[min(k + 1, t.size - 1)]
        if hi <= lo:
            return float(d[k])
        res = minimize_scalar(
            lambda x: float(np.sum((self.spline(x) - point) ** 2)),
            bounds=(lo, hi),
            method="bounded",
            options={"xatol": 1e-13 * self.size},
        )
        return float(min(d[k], np.sqrt(max(res.fun, 0.0))))

    @property
    def length(self) -> float:
        return float(self.length_dense[-1])

    def sample(self, n: int):
        """``n`` points equally spaced in arc length (closed: without repeating the first):
        complex positions ``c`` and unit tangents ``τ`` (``None`` for a polyline: use
        :func:`_discrete_tangents`)."""
        s = np.linspace(0.0, self.length, n, endpoint=not self.closed)
        t = np.interp(s, self.length_dense, self.param_dense)
        if self.smooth:
            x = self.spline(t)
            d = self.spline(t, 1)
            tau = (d[:, 0] + 1j * d[:, 1]) / np.linalg.norm(d, axis=1)
            return x[:, 0] + 1j * x[:, 1], tau
        x = np.stack(
            [np.interp(t, self.knots, self.q[:, 0]), np.interp(t, self.knots, self.q[:, 1])], 1
        )
        return x[:, 0] + 1j * x[:, 1], None


def _discrete_tangents(z: np.ndarray, closed: bool) -> np.ndarray:
    """Unit tangents of a sampled curve (complex), from chord-weighted central differences."""
    if closed:
        fwd = np.roll(z, -1) - z
        bwd = z - np.roll(z, 1)
    else:
        fwd = np.empty_like(z)
        bwd = np.empty_like(z)
        fwd[:-1] = z[1:] - z[:-1]
        fwd[-1] = fwd[-2]
        bwd[1:] = z[1:] - z[:-1]
        bwd[0] = bwd[1]
    lf, lb = np.abs(fwd), np.abs(bwd)
    t = (lb * fwd / lf + lf * bwd / lb) / (lf + lb)
    return t / np.abs(t)


def base_curve(points, *, closed: bool = False, samples: int = 64) -> np.ndarray:
    """A smooth base curve through the given points in z = 0, sampled (Section 4.1, Fig. 15(a)).

    A cubic spline in the chord-length parameter, natural for an open curve and periodic for a
    closed one, evaluated at ``samples`` points equally spaced in arc length (a closed curve's
    first point is not repeated).

    Parameters
    ----------
    points : (k, 2) or (k, 3) array_like
        Points the curve passes through (z must be 0).

    Returns
    -------
    (samples, 3) ndarray with z = 0.
    """
    if samples < 2:
        raise InputError(f"samples must be at least 2, got {samples}")
    z, _ = _Curve(points, closed=closed, smooth=True).sample(int(samples))
    return np.stack([z.real, z.imag, np.zeros(z.size)], axis=1)


# ---------------------------------------------------------------------------------- surface
def _sqrt_branch(c: np.ndarray, closed: bool, dense: np.ndarray | None = None):
    """Continuous square root along the curve starting from the principal value; the total
    change of the argument of ``c`` (on ``dense`` samples when given)."""
    theta = np.unwrap(np.angle(c))
    probe = c if dense is None else dense
    th = np.unwrap(np.angle(np.concatenate([probe, probe[:1]]) if closed else probe))
    return np.sqrt(np.abs(c)) * np.exp(0.5j * theta), float(th[-1] - th[0])


def wunderlich_surface(c, tangents, u, a0: float, a1: float, *, side: int = 1, c_star=None):
    """Points of the Wunderlich surface over base points ``c`` for the heights parameters ``u``.

    Parameters
    ----------
    c : (n,) complex array_like
        Base curve points relative to the origin.
    tangents : (n,) complex array_like
        Unit tangents of ``c``.
    u : (m,) array_like
        Ruling parameters (the ``z*`` of Φ*).
    c_star : (n,) complex, optional
        The branch of ``√c`` to use (default: continued from the principal value).

    Returns
    -------
    (m, n, 3) ndarray
        ``x(u_a, v_b)`` relative to the origin: Eq. (A) of the module notes, then map (6).
    """
    c = np.asarray(c, np.complex128)
    tau = np.asarray(tangents, np.complex128)
    u = np.asarray(u, np.float64)
    cs = _sqrt_branch(c, False)[0] if c_star is None else np.asarray(c_star, np.complex128)
    tau_star = tau * np.conj(cs) / np.abs(cs)  # unit tangent of c* = √c  (ċ* = ċ / 2c*)
    n_star = 1j * tau_star
    zeta_star = cs[None, :] + side * u[:, None] * n_star[None, :]
    zeta = zeta_star**2
    z = np.broadcast_to((a0 * u**2 + a1 * u)[:, None], zeta.shape)
    return np.stack([zeta.real, zeta.imag, z], axis=2)


# ---------------------------------------------------------------------------------- results
@dataclass(frozen=True)
class WunderlichReport:
    """How the sampling range was chosen and what the sampled mesh measures.

    ``u_fold``: the first ``u`` where the surface breaks down (``inf`` if never), with
    ``fold_reason``; ``u_ground``: where ``z = a0 u² + a1 u`` returns to 0 (``inf`` if never);
    ``u_max`` the range used, ``automatic`` whether it was chosen here, ``limit`` which criterion
    set it ("fold", "ground", "size" or "user").
    """

    u_max: float
    automatic: bool
    limit: str
    u_fold: float
    fold_reason: str
    u_ground: float
    u_size: float
    winding: float
    midline_deviation_max: float
    midline_deviation_mean: float
    planarity_u_max: float
    planarity_v_max: float
    warnings: tuple[str, ...] = ()

    def as_dict(self) -> dict[str, Any]:
        d = dict(self.__dict__)
        d["warnings"] = list(self.warnings)
        for k, v in d.items():
            if isinstance(v, float) and not np.isfinite(v):
                d[k] = None
        return d


@dataclass(frozen=True, eq=False)
class WunderlichResult:
    """A sampled Wunderlich surface.

    Attributes
    ----------
    mesh : QuadMesh
        ``m × n`` vertices; for an open base curve built by ``QuadMesh.from_grid(grid)`` (family
        U: the steepest-descent parabolas, ``Polyline.index`` = ``b``; family V: the horizontal
        lines, index ``a``), for a closed one with the faces wrapping around (no ``grid_ij``;
        vertex ``a * n + b`` is ``grid[a, b]``).
    grid : (m, n, 3) ndarray
        ``grid[a, b] = x(u_a, v_b)``: ``a`` along the steepest-descent lines, ``b`` along the base
        curve; ``grid[0]`` is the base curve.
    u_values : (m,) ndarray
        ``0 = u_0 < … < u_{m−1} = u_max``.
    u_planes : PlaneFamily
        ``n`` planes of the parabolas (family U, one per base-curve sample).
    v_planes : PlaneFamily
        ``m`` horizontal planes ``z = a0 u_a² + a1 u_a`` (family V).
    base : (n, 3) ndarray
        The base-curve samples ``c`` (world coordinates, z = 0).
    base_star : (n, 2) ndarray
        ``c* = √c`` relative to the origin (Fig. 15(a), red).
    rulings_star : (n, 2) ndarray
        Top views ``s n*`` of the rulings of Φ* (unit).
    report : WunderlichReport
    """

    mesh: QuadMesh
    grid: np.ndarray
    u_values: np.ndarray
    u_planes: PlaneFamily
    v_planes: PlaneFamily
    base: np.ndarray
    base_star: np.ndarray
    rulings_star: np.ndarray
    origin: np.ndarray
    a0: float
    a1: float
    side: int
    closed: bool
    report: WunderlichReport

    @property
    def u_range(self) -> tuple[float, float]:
        return float(self.u_values[0]), float(self.u_values[-1])


# ---------------------------------------------------------------------------------- helpers
def _cdot(a, b):
    """Real dot product of complex numbers seen as plane vectors."""
    return (a * np.conj(b)).real


def _ccross(a, b):
    """z-component of the cross product of complex numbers seen as plane vectors."""
    return (np.conj(a) * b).imag


def _fold_limit(cs, n_star, side, closed, n_columns):
    """First ``u > 0`` where adjacent rulings of Φ* meet (the discrete evolute) or a ruling
    sweeps over the branch point ζ* = 0; returns ``(u, reason)``.  ``cs`` are equally spaced
    in arc length; the reason names the nearest of the ``n_columns`` mesh columns."""
    ns = side * n_star
    if closed:
        dc, dn = np.roll(cs, -1) - cs, np.roll(ns, -1) - ns
        nxt = np.roll(np.arange(cs.size), -1)
    else:
        dc, dn = cs[1:] - cs[:-1], ns[1:] - ns[:-1]
        nxt = np.arange(1, cs.size)
    k = np.arange(dc.size)
    # ruling edge E(u) = dc + u dn reverses its component along dc at u = −|dc|² / (dn·dc)
    proj = _cdot(dn, dc)
    with np.errstate(divide="ignore"):
        u_conv = np.where(proj < 0, -(np.abs(dc) ** 2) / np.where(proj < 0, proj, -1.0), np.inf)
    # the origin passes from one side of the ruling lines to the other between k and nxt[k]
    sidec = _ccross(ns, -cs)  # the origin's side of ruling line k
    u0 = -_cdot(cs, ns)  # where ruling k comes closest to the origin
    flips = np.sign(sidec[k]) != np.sign(sidec[nxt])
    w = np.abs(sidec[k]) / np.maximum(np.abs(sidec[k]) + np.abs(sidec[nxt]), 1e-300)
    u_cross = (1 - w) * u0[k] + w * u0[nxt]
    u_branch = np.where(flips & (u_cross > 0), u_cross, np.inf)
    kc, kb = int(np.argmin(u_conv)), int(np.argmin(u_branch))
    if not np.isfinite(u_conv[kc]) and not np.isfinite(u_branch[kb]):
        return np.inf, "none"

    def column(k: int) -> int:
        frac = (k + 0.5) / (cs.size if closed else cs.size - 1)
        return int(round(frac * (n_columns if closed else n_columns - 1))) % n_columns

    if u_conv[kc] <= u_branch[kb]:
        return float(u_conv[kc]), f"rulings converge (evolute of c*) near column {column(kc)}"
    return float(
        u_branch[kb]
    ), f"a ruling passes through the origin (branch point) near column {column(kb)}"


def _parabola_planes(c, cs, n_star, side, a0, a1, origin):
    """Planes of the u-lines ``A + B u + C u²`` (one per base sample)."""
    A = np.stack([c.real + origin[0], c.imag + origin[1], np.zeros(c.size)], 1)
    bh = 2 * side * cs * n_star
    ch = n_star**2
    B = np.stack([bh.real, bh.imag, np.full(c.size, a1)], 1)
    C = np.stack([ch.real, ch.imag, np.full(c.size, a0)], 1)
    nrm = np.cross(B, C)
    ln = np.linalg.norm(nrm, axis=1)
    degenerate = ln <= 1e-12 * np.linalg.norm(B, axis=1) * np.linalg.norm(C, axis=1)
    if degenerate.any():
        # B ∥ C: the u-line is a straight ray (its ruling of Φ* passes through ζ* = 0); any
        # plane through it will do: take the vertical one (B has a horizontal part, 2|c*| ≠ 0)
        alt = np.cross(B, np.array([0.0, 0.0, 1.0]))
        nrm = np.where(degenerate[:, None], alt, nrm)
        ln = np.linalg.norm(nrm, axis=1)
    nrm = nrm / ln[:, None]
    return PlaneFamily(nrm, np.einsum("ij,ij->i", nrm, A))


def _closed_faces(m: int, n: int) -> np.ndarray:
    ga, gb = np.meshgrid(np.arange(m - 1), np.arange(n), indexing="ij")
    a, b = ga.ravel(), gb.ravel()
    b1 = (b + 1) % n
    return np.stack([a * n + b, (a + 1) * n + b, (a + 1) * n + b1, a * n + b1], 1).astype(np.int64)


def wunderlich_mesh(
    curve_points,
    origin,
    a0: float,
    a1: float,
    m: int,
    n: int,
    *,
    u_max: float | None = None,
    side: int = 1,
    closed: bool = False,
    smooth: bool = True,
    u_fraction: float = 0.5,
) -> WunderlichResult:
    """Sample a Wunderlich surface into an ``m × n`` quad mesh (Section 4.1, Eqs. 5–6, Fig. 15).

    Parameters
    ----------
    curve_points : (k, 2) or (k, 3) array_like
        The base curve ``c`` in ``z = 0``: the points a cubic spline passes through
        (``smooth=True``, see :func:`base_curve`) or the vertices of a polyline (``smooth=False``).
    origin : (2,) array_like
        Position ``(x, y)`` of the origin of the conformal map ``ζ ↦ √ζ``.  It must not lie on
        the curve, and the curve must not wind around it (:class:`InputError` otherwise).
    a0, a1 : float
        The height ``z = a0 u² + a1 u`` of map (6) (not both zero).
    m, n : int
        Samples along the steepest-descent lines (``u``) and along the base curve (``v``,
        equally spaced in arc length).
    u_max : float, optional
        Range ``u ∈ [0, u_max]``.  Chosen automatically when omitted: ``u_fraction`` times the
        first fold of the surface (rulings of Φ* converging, or a ruling through the branch
        point), or where the surface comes back to ``z = 0`` (``a0 a1 < 0``), or the size of
        ``c*`` — whichever is smallest; reported in ``report``.
    side : {+1, −1}
        ``+1``: the surface grows to the left of the base curve's direction of travel (inside a
        counter-clockwise closed curve), ``−1`` to the right.
    closed : bool
        The base curve is closed (the mesh wraps around).

    Returns
    -------
    WunderlichResult
    """
    if side not in (1, -1):
        raise InputError(f"side must be +1 or -1, got {side}")
    a0, a1 = float(a0), float(a1)
    if not (np.isfinite(a0) and np.isfinite(a1)):
        raise InputError("a0 and a1 must be finite")
    if a0 == 0.0 and a1 == 0.0:
        raise InputError("a0 and a1 are both zero: the surface would be flat (z = 0)")
    m, n = int(m), int(n)
    if m < 2:
        raise InputError(
            f"m (samples along the steepest-descent lines) must be at least 2, got {m}"
        )
    if n < (3 if closed else 2):
        raise InputError(
            f"n (samples along the base curve) must be at least {3 if closed else 2}, got {n}"
        )
    if not 0.0 < u_fraction <= 1.0:
        raise InputError(f"u_fraction must lie in (0, 1], got {u_fraction}")
    o = np.asarray(origin, np.float64).reshape(-1)
    if o.shape != (2,) or not np.isfinite(o).all():
        raise InputError(f"origin must be two finite numbers (x, y), got {origin!r}")
    curve = _Curve(curve_points, closed=closed, smooth=smooth)

    c_world, tau = curve.sample(n)
    c = c_world - (o[0] + 1j * o[1])
    # the origin: not on the curve, not wound around
    probe_n = max(16 * n, 512) if smooth else n
    probe, _ = curve.sample(probe_n)
    probe = probe - (o[0] + 1j * o[1])
    if smooth:
        dmin = curve.distance_to(o, probe_n)
    else:
        q = curve.q[:, 0] + 1j * curve.q[:, 1] - (o[0] + 1j * o[1])
        a_, b_ = q[:-1], q[1:]
        t = np.clip(_cdot(-a_, b_ - a_) / np.abs(b_ - a_) ** 2, 0.0, 1.0)
        dmin = float(np.abs(a_ + t * (b_ - a_)).min())
    if dmin <= 1e-9 * max(curve.size, 1e-300):
        raise InputError(
            f"the origin ({o[0]:.6g}, {o[1]:.6g}) lies on the base curve: √ζ is singular there; "
            "move the origin off the curve"
        )
    _, winding_angle = _sqrt_branch(c, closed, probe)
    winding = winding_angle / (2 * np.pi)
    if closed and abs(winding) > 0.5:
        raise InputError(
            f"the closed base curve winds {winding:+.0f} times around the origin ({o[0]:.6g}, {o[1]:.6g}); "
            "place the origin outside the curve"
        )
    if not closed and abs(winding_angle) >= 2 * np.pi * (1 - 1e-9):
        raise InputError(
            f"the base curve turns {np.degrees(winding_angle):.1f}° around the origin "
            f"({o[0]:.6g}, {o[1]:.6g}): it must not wind around it; move the origin"
        )
    if tau is None:
        tau = _discrete_tangents(c, closed)
    cs, _ = _sqrt_branch(c, closed)
    tau_star = tau * np.conj(cs) / np.abs(cs)
    n_star = 1j * tau_star

    # the automatic range (on a dense sampling of a spline, on the samples of a polyline)
    if smooth:
        pc, ptau = curve.sample(probe_n)
        pc = pc - (o[0] + 1j * o[1])
        pcs, _ = _sqrt_branch(pc, closed)
        pn = 1j * ptau * np.conj(pcs) / np.abs(pcs)
        u_fold, fold_reason = _fold_limit(pcs, pn, side, closed, n)
    else:
        u_fold, fold_reason = _fold_limit(cs, n_star, side, closed, n)
    u_ground = -a1 / a0 if a0 != 0.0 and -a1 / a0 > 0 else np.inf
    star_pts = np.stack([cs.real, cs.imag], 1)
    u_size = float(np.linalg.norm(star_pts.max(axis=0) - star_pts.min(axis=0)))
    warnings: list[str] = []
    if u_max is None:
        cands = {"fold": u_fraction * u_fold, "ground": u_ground, "size": u_size}
        limit = min(cands, key=lambda k: cands[k])
        umax = float(cands[limit])
        automatic = True
    else:
        umax = float(u_max)
        if not np.isfinite(umax) or umax <= 0:
            raise InputError(f"u_max must be a positive number, got {u_max!r}")
        limit, automatic = "user", False
        if umax >= u_fold:
            warnings.append(
                f"u_max = {umax:.4g} passes the fold at u = {u_fold:.4g} ({fold_reason})"
            )
    if not umax > 0:
        raise InputError("no usable u range: the surface folds immediately at the base curve")

    u = np.linspace(0.0, umax, m)
    local = wunderlich_surface(c, tau, u, a0, a1, side=side, c_star=cs)
    grid = local + np.array([o[0], o[1], 0.0])
    if closed:
        mesh = QuadMesh(grid.reshape(-1, 3), _closed_faces(m, n))
    else:
        mesh = QuadMesh.from_grid(grid)

    u_planes = _parabola_planes(c, cs, n_star, side, a0, a1, o)
    z = a0 * u**2 + a1 * u
    v_planes = PlaneFamily.parallel([0.0, 0.0, 1.0], z)
    # measured quality
    dev = 90.0 - midline_angles(mesh.vertices, mesh.faces)
    extent = float(
        np.linalg.norm(grid.reshape(-1, 3).max(axis=0) - grid.reshape(-1, 3).min(axis=0))
    )
    du = np.abs(np.einsum("bk,abk->ab", u_planes.normals, grid) - u_planes.offsets[None, :]).max()
    dv = np.abs(grid[:, :, 2] - z[:, None]).max()
    report = WunderlichReport(
        u_max=umax,
        automatic=automatic,
        limit=limit,
        u_fold=float(u_fold),
        fold_reason=fold_reason,
        u_ground=float(u_ground),
        u_size=u_size,
        winding=float(winding),
        midline_deviation_max=float(dev.max()),
        midline_deviation_mean=float(dev.mean()),
        planarity_u_max=float(du / extent),
        planarity_v_max=float(dv / extent),
        warnings=tuple(warnings),
    )
    return WunderlichResult(
        mesh=mesh,
        grid=grid,
        u_values=u,
        u_planes=u_planes,
        v_planes=v_planes,
        base=np.stack([c_world.real, c_world.imag, np.zeros(n)], 1),
        base_star=star_pts,
        rulings_star=np.stack([(side * n_star).real, (side * n_star).imag], 1),
        origin=o.copy(),
        a0=a0,
        a1=a1,
        side=side,
        closed=closed,
        report=report,
    )
