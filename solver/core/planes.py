"""Families of planes, the planes U_j of the planar parameter lines (paper Section 2.1.1).

A mesh with planar parameter lines has families of polylines lying in planes ``U_0, U_1, ...``
(Section 2.1.1).  This module holds what every section shares:

* :class:`PlaneFamily` — an ordered family of planes, with its constructors (parallel planes,
  a pencil through an axis, planes through points, the JSON form of the command line);
* :func:`vertical_normal` and :func:`surface_d_span` — the vertical planes of the (d, θ)
  quality map of Section 2.2.1;
* :func:`family_from_planes` — general planes given by normal and offset;
* :func:`family_parallel_to_directions` — planes that contain given sun directions (Fig. 22),
  so that light at those times of day passes between the beams.

The choice of a family for P+PQ (interpolated picks, automatic planes, warnings) is in
:mod:`solver.pq.plane_choice`.

Planes are stored as unit normals ``n_k`` and offsets ``o_k``: plane k holds the points with
``n_k · x = o_k``.  Vertical planes of the quality map have ``n = (−sin θ, cos θ, 0)`` and
``o = d + n · c`` with c the barycentre of the surface.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from solver.core.errors import InputError

__all__ = [
    "PlaneFamily",
    "family_from_planes",
    "family_parallel_to_directions",
    "surface_d_span",
    "vertical_d_theta",
    "vertical_normal",
]

_VERTICAL_TOL = 1e-12
# beyond this a component's square overflows: such a direction is divided by its largest
# component before its norm is taken
_HUGE = 1e150


def _tame(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows of ``v`` with a component beyond ``_HUGE`` divided by their largest component
    (so that the norm of a direction such as (1e308, 1e308, 0) does not overflow), and the
    divisor of each row (1 for the others; non-finite rows come out non-finite)."""
    v = np.asarray(v, dtype=np.float64)
    big = np.abs(v).max(axis=-1, keepdims=True)
    scale = np.where(big > _HUGE, big, 1.0)
    with np.errstate(invalid="ignore"):  # inf / inf: a non-finite row stays non-finite
        return v / scale, scale[..., 0]


def vertical_normal(theta) -> np.ndarray:
    """Unit normal ``(−sin θ, cos θ, 0)`` of the vertical plane of direction θ (Section 2.2.1).

    Parameters
    ----------
    theta : float or (k,) array_like
        Direction angle(s) against the x axis, radians.

    Returns
    -------
    (3,) or (k, 3) ndarray
    """
    t = np.asarray(theta, dtype=np.float64)
    return np.stack([-np.sin(t), np.cos(t), np.zeros_like(t)], axis=-1)


# ---------------------------------------------------------------------------- the family
@dataclass(frozen=True, eq=False)
class PlaneFamily:
    """An ordered family of planes ``n_k · x = o_k`` (the planes U_j of Section 2.1.1).

    Attributes
    ----------
    normals : (N, 3) ndarray
        Unit normals, consistently oriented (neighbours have positive dot products).
    offsets : (N,) ndarray
        Plane k holds the points with ``normals[k] · x = offsets[k]``.
    vertical : bool
        True when every normal is horizontal (the planes are vertical); computed from the
        normals (passing True for non-vertical normals is an error).
    """

    normals: np.ndarray
    offsets: np.ndarray
    vertical: bool = False

    def __post_init__(self):
        n = np.array(self.normals, dtype=np.float64, copy=True).reshape(-1, 3)
        o = np.array(self.offsets, dtype=np.float64, copy=True).reshape(-1)
        if n.shape[0] == 0:
            raise InputError("a plane family needs at least one plane")
        if o.size != n.shape[0]:
            raise InputError(f"{n.shape[0]} plane normals but {o.size} offsets")
        n, scale = _tame(n)
        o = o / scale  # n · x = o, both sides divided
        length = np.linalg.norm(n, axis=1)
        bad = ~(np.isfinite(length) & (length > 0) & np.isfinite(o))
        if bad.any():
            raise InputError(
                f"plane {int(np.flatnonzero(bad)[0])} has a zero or non-finite normal or offset"
            )
        n /= length[:, None]
        o /= length
        vertical = bool(np.all(np.abs(n[:, 2]) <= _VERTICAL_TOL))
        if self.vertical and not vertical:
            k = int(np.argmax(np.abs(n[:, 2])))
            raise InputError(f"plane {k} of a vertical family has a normal with z = {n[k, 2]:.3g}")
        n.setflags(write=False)
        o.setflags(write=False)
        object.__setattr__(self, "normals", n)
        object.__setattr__(self, "offsets", o)
        object.__setattr__(self, "vertical", vertical)

    def __len__(self) -> int:
        return int(self.offsets.size)

    # -------------------------------------------------------------- constructors
    @classmethod
    def parallel(cls, normal, offsets) -> PlaneFamily:
        """Parallel planes ``normal · x = offsets[k]`` (``normal`` is normalised first, and the
        offsets are taken as distances along the unit normal)."""
        n, _ = _tame(np.asarray(normal, np.float64).reshape(3))
        length = float(np.linalg.norm(n))
        if not length >= 1e-12:
            raise InputError("the normal of parallel planes must not be zero or non-finite")
        o = np.asarray(offsets, np.float64).reshape(-1)
        return cls(np.tile(n / length, (o.size, 1)), o)

    @classmethod
    def pencil(cls, axis_point, axis_direction, angles, *, reference=None) -> PlaneFamily:
        """Planes through a common axis (a pencil), plane ``k`` turned by ``angles[k]`` radians.

        The normal of plane ``k`` is ``cos θ e1 + sin θ e2`` where ``e1`` is ``reference`` made
        perpendicular to the axis (default: any perpendicular) and ``e2 = axis × e1``.
        """
        p = np.asarray(axis_point, np.float64).reshape(3)
        a, _ = _tame(np.asarray(axis_direction, np.float64).reshape(3))
        la = float(np.linalg.norm(a))
        if not la >= 1e-12:
            raise InputError("the axis direction of a pencil must not be zero or non-finite")
        a = a / la
        if reference is None:
            reference = np.eye(3)[int(np.argmin(np.abs(a)))]
        e1, _ = _tame(np.asarray(reference, np.float64).reshape(3))
        e1 = e1 - (e1 @ a) * a
        if np.linalg.norm(e1) < 1e-12:
            raise InputError("the reference direction of a pencil must not be parallel to its axis")
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(a, e1)
        th = np.asarray(angles, np.float64).reshape(-1)
        normals = np.cos(th)[:, None] * e1 + np.sin(th)[:, None] * e2
        return cls(normals, normals @ p)

    @classmethod
    def from_json(cls, data: Any) -> PlaneFamily:
        """Build a family from JSON data, one of

        - ``{"normals": [[x, y, z], …], "offsets": [d, …]}``
        - ``{"planes": [{"normal": [...], "offset": d} | {"normal": [...], "point": [...]}, …]}``
        - ``{"parallel": {"normal": [...], "offsets": [...]}}``
        - ``{"pencil": {"point": [...], "direction": [...], "angles_deg": [...],
          "reference": [...] (optional)}}``
        """
        if not isinstance(data, dict):
            raise InputError("a plane family must be a JSON object")
        try:
            if "normals" in data:
                return cls(np.asarray(data["normals"], float), np.asarray(data["offsets"], float))
            if "planes" in data:
                normals, offsets = [], []
                for k, pl in enumerate(data["planes"]):
                    n = np.asarray(pl["normal"], float).reshape(3)
                    ln = float(np.linalg.norm(_tame(n)[0]))
                    if not ln >= 1e-12:
                        raise InputError(f"plane {k} has a zero or non-finite normal")
                    if "offset" in pl:
                        normals.append(n)
                        offsets.append(float(pl["offset"]))
                    elif "point" in pl:
                        normals.append(n)
                        offsets.append(float(n @ np.asarray(pl["point"], float).reshape(3)))
                    else:
                        raise InputError(f"plane {k} needs an 'offset' or a 'point'")
                return cls(np.asarray(normals), np.asarray(offsets))
            if "parallel" in data:
                d = data["parallel"]
                return cls.parallel(d["normal"], d["offsets"])
            if "pencil" in data:
                d = data["pencil"]
                return cls.pencil(
                    d["point"],
                    d["direction"],
                    np.radians(np.asarray(d["angles_deg"], float)),
                    reference=d.get("reference"),
                )
        except (KeyError, TypeError, ValueError) as exc:
            if isinstance(exc, InputError):
                raise
            raise InputError(f"malformed plane family: {exc!r}") from exc
        raise InputError(
            "a plane family needs 'normals'+'offsets', 'planes', 'parallel' or 'pencil'"
        )

    def to_json(self) -> dict[str, list]:
        return {"normals": self.normals.tolist(), "offsets": self.offsets.tolist()}

    @classmethod
    def from_d_theta(cls, d, theta, *, centroid) -> PlaneFamily:
        """Vertical planes (d, θ) of the quality map, about ``centroid`` (Section 2.2.1)."""
        d = np.asarray(d, dtype=np.float64).reshape(-1)
        n = vertical_normal(np.asarray(theta, dtype=np.float64).reshape(-1))
        c = np.asarray(centroid, dtype=np.float64).reshape(3)
        return cls(n, d + n @ c, vertical=True)

    def plane(self, k: int) -> tuple[np.ndarray, float]:
        """Plane k as ``(normal, offset)``."""
        return self.normals[k].copy(), float(self.offsets[k])

    def signed_distances(self, points) -> np.ndarray:
        """(n_points, n_planes) signed distances ``n_j · x − o_j`` of the points to every plane."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        return p @ self.normals.T - self.offsets

    def d_theta(self, centroid) -> tuple[np.ndarray, np.ndarray]:
        """(d, θ) of vertical planes about ``centroid``, θ in [0, π) (for the quality map).

        Raises
        ------
        InputError
            When the family is not vertical.
        """
        if not self.vertical:
            raise InputError("only a family of vertical planes has (d, theta) coordinates")
        return vertical_d_theta(self.normals, self.offsets, centroid)

    def fractional_index(self, points) -> np.ndarray:
        """The plane parameter φ of points: φ = j on plane j, linear in between (NOTES.md).

        Between planes j and j + 1, ``φ = j + s_j / (s_j − s_{j+1})`` with ``s`` the signed
        distances; before the first and after the last plane the end gap is extrapolated.
        Where several pairs bracket a point (a family that is not parallel) the pair nearest
        to it (smallest ``|s_j| + |s_{j+1}|``) is used, the rule of
        :func:`solver.pq.field.plane_parameter`.  A single plane gives ``φ = −s_0``.

        Returns
        -------
        (k,) ndarray
        """
        s = self.signed_distances(points)  # (k, N)
        n = s.shape[1]
        if n == 1:
            return -s[:, 0]
        a, b = s[:, :-1], s[:, 1:]
        den = np.where(a == b, 1.0, a - b)
        frac = a / den
        bracket = (a * b <= 0.0) & (a != b)
        cost = np.where(bracket, np.abs(a) + np.abs(b), np.inf)
        j = np.argmin(cost, axis=1)
        rows = np.arange(s.shape[0])
        has = np.isfinite(cost[rows, j])
        first = frac[:, 0]
        last = (n - 2) + frac[:, -1]
        use_first = np.abs(first) <= np.abs(last - (n - 1))
        return np.where(has, j + frac[rows, j], np.where(use_first, first, last))

    def normal_at(self, phi) -> np.ndarray:
        """(k, 3) unit normals interpolated at plane parameters φ (ends extended constantly).

        Vertical families interpolate θ, so the normals stay horizontal and unit.
        """
        phi = np.asarray(phi, dtype=np.float64).reshape(-1)
        n = len(self)
        if n == 1:
            return np.repeat(self.normals, phi.size, axis=0)
        p = np.clip(phi, 0.0, n - 1)
        j = np.minimum(np.floor(p).astype(np.int64), n - 2)
        w = (p - j)[:, None]
        if self.vertical:
            theta = np.unwrap(np.arctan2(-self.normals[:, 0], self.normals[:, 1]))
            t = (1.0 - w[:, 0]) * theta[j] + w[:, 0] * theta[j + 1]
            return vertical_normal(t)
        v = (1.0 - w) * self.normals[j] + w * self.normals[j + 1]
        return v / np.linalg.norm(v, axis=1, keepdims=True)


def vertical_d_theta(normals, offsets, centroid) -> tuple[np.ndarray, np.ndarray]:
    """(d, θ) of vertical planes ``n · x = offset`` about ``centroid``, θ in [0, π): the
    signed distance of the plane from the centroid and the angle of its trace with the x axis
    (the quality map's coordinates, Sec. 2.2.1)."""
    n = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    c = np.asarray(centroid, dtype=np.float64).reshape(3)
    theta = np.arctan2(-n[:, 0], n[:, 1])
    d = np.asarray(offsets, dtype=np.float64).reshape(-1) - n @ c
    half_turns = np.floor(theta / np.pi)
    theta = theta - half_turns * np.pi
    return np.where(np.mod(half_turns, 2.0) == 1.0, -d, d), theta


def _reference_orientation(normals: np.ndarray) -> np.ndarray:
    """Signs that orient normals consistently along the leading axis of Σ n nᵀ.

    The axis takes the sign that keeps the first normal as it is.
    """
    _, vecs = np.linalg.eigh(normals.T @ normals)
    ref = vecs[:, -1]
    if normals[0] @ ref < 0:
        ref = -ref
    dots = normals @ ref
    return np.where(dots < 0.0, -1.0, 1.0)


# ---------------------------------------------------------------------------- construction
def surface_d_span(surface, theta: float, *, centroid=None) -> tuple[float, float]:
    """Range of d over the surface for vertical planes of direction θ (Section 2.2.1).

    Returns ``(min, max)`` of ``n(θ) · (v − c)`` over the vertices; c defaults to the surface
    centroid.
    """
    c = np.asarray(surface.centroid if centroid is None else centroid, dtype=np.float64)
    s = (np.asarray(surface.vertices) - c) @ vertical_normal(float(theta))
    return float(s.min()), float(s.max())


def family_from_planes(normals, offsets, *, centroid=None, sort: bool = True) -> PlaneFamily:
    """A family from planes given by normal and offset (``n · x = o``).

    Parameters
    ----------
    normals : (N, 3) array_like
    offsets : (N,) array_like
    centroid : (3,) array_like, keyword-only, optional
        Origin for sorting (default the coordinate origin).
    sort : bool, keyword-only
        Sort the planes by their signed offset from ``centroid`` (``o − n · c``) after
        orienting the normals consistently (along the planes' mean axis, keeping the first
        plane's orientation); False keeps the given order.

    Returns
    -------
    PlaneFamily
    """
    fam = PlaneFamily(normals, offsets)
    sign = _reference_orientation(fam.normals)
    n = fam.normals * sign[:, None]
    o = fam.offsets * sign
    if sort:
        c = np.zeros(3) if centroid is None else np.asarray(centroid, dtype=np.float64).reshape(3)
        order = np.argsort(o - n @ c, kind="stable")
        n, o = n[order], o[order]
    return PlaneFamily(n, o)


def family_parallel_to_directions(directions, points, *, axis=None) -> PlaneFamily:
    """Planes containing given sun directions, to let light pass the beams (Fig. 22, Sec. 6.1).

    Plane k contains the light direction ``s_k`` and a fixed horizontal axis ``a`` and passes
    through ``points[k]``: light parallel to ``s_k`` then runs inside plane k and passes between
    the beams that lie in it.  Its normal is ``s_k × a``.

    Parameters
    ----------
    directions : (N, 3) array_like
        Light (sun) directions, any length and sign, in the order of the family.
    points : (N, 3) or (3,) array_like
        A point on each plane (one point: all planes through it, so they meet in one line,
        Fig. 5(b)).
    axis : (3,) array_like, keyword-only, optional
        The horizontal axis; default the horizontal direction most nearly orthogonal to all
        light directions (smallest eigenvector of Σ s_h s_hᵀ of their horizontal parts), so
        that every ``s_k × a`` is well conditioned.  For a sun path from east over south to
        west this is the north–south axis.

    Returns
    -------
    PlaneFamily
        In the given order, normals oriented consistently.

    Raises
    ------
    InputError
        When a light direction is parallel to the axis (no plane is defined).
    """
    s = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
    if s.shape[0] == 0:
        raise InputError("no light directions were given")
    s, _ = _tame(s)
    sl = np.linalg.norm(s, axis=1)
    good = np.isfinite(sl) & (sl > 0)
    if not good.all():
        raise InputError(f"light direction {int(np.flatnonzero(~good)[0])} is zero or not finite")
    s = s / sl[:, None]
    p = np.asarray(points, dtype=np.float64)
    p = np.broadcast_to(p.reshape(-1, 3) if p.size != 3 else p.reshape(1, 3), s.shape)
    if axis is None:
        _, vecs = np.linalg.eigh(s[:, :2].T @ s[:, :2])
        a = np.array([vecs[0, 0], vecs[1, 0], 0.0])
    else:
        a = np.asarray(axis, dtype=np.float64).reshape(3)
        if abs(a[2]) > 1e-9 * np.linalg.norm(a) or not np.linalg.norm(a) > 0:
            raise InputError(f"the axis of the sun planes must be horizontal, got {a.tolist()}")
        a = a / np.linalg.norm(a)
    n = np.cross(s, a)
    nl = np.linalg.norm(n, axis=1)
    bad = nl <= 1e-6
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise InputError(
            f"light direction {k} {s[k].round(6).tolist()} is parallel to the axis {a.round(6).tolist()}: "
            "no plane contains both"
        )
    n /= nl[:, None]
    sign = _reference_orientation(n)
    n *= sign[:, None]
    return PlaneFamily(n, (n * p).sum(axis=1))
