"""Nodes: the vertices where beams meet, with the angles a node detail needs (paper Fig. 25).

At a node the beams cross at the *node angle* (between their edges' tangents), their planes
meet at the *plane angle*, and each beam plane leans against the surface normal by the
node's *torsion* (zero when the plane holds the normal, as a torsion-free node wants).  Nodes
whose valence and angles agree within a tolerance (0.5° by default) are one *node type*: the
repetition that makes a structure cheap (Fig. 25(b)).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from solver.fabrication.beams import Beam

__all__ = ["Node", "build_nodes", "node_types"]


@dataclass(frozen=True, eq=False)
class Node:
    """A vertex where two or more beams meet.

    ``beams`` are the beam names, ``planes`` their (normal, offset), ``tangents`` the unit
    directions of their edges at the node; ``angles_deg`` the node angle of every pair of beams
    (in the order (0, 1), (0, 2), …, (1, 2), …), in [0°, 180°]; ``plane_angles_deg`` the angle
    between their planes, in [0°, 90°]; ``torsion_deg`` per beam, in [0°, 90°].
    """

    vertex: int
    position: np.ndarray
    valence: int
    beams: tuple[str, ...]
    planes: tuple[tuple[np.ndarray, float], ...]
    tangents: np.ndarray
    angles_deg: np.ndarray
    plane_angles_deg: np.ndarray
    torsion_deg: np.ndarray
    type: int = -1

    def signature(self) -> np.ndarray:
        """What makes two nodes the same part: node angles folded to [0°, 90°] (a node turned
        over), the plane angles and the torsions, each sorted."""
        folded = np.minimum(self.angles_deg, 180.0 - self.angles_deg)
        return np.concatenate(
            [np.sort(folded), np.sort(self.plane_angles_deg), np.sort(self.torsion_deg)]
        )

    def as_dict(self) -> dict:
        return {
            "vertex": self.vertex,
            "position": self.position.tolist(),
            "valence": self.valence,
            "type": self.type,
            "beams": [
                {
                    "name": name,
                    "plane": {"normal": n.tolist(), "offset": float(o)},
                    "tangent": t.tolist(),
                    "torsion_deg": float(tor),
                }
                for name, (n, o), t, tor in zip(
                    self.beams, self.planes, self.tangents, self.torsion_deg, strict=True
                )
            ],
            "angles_deg": self.angles_deg.tolist(),
            "plane_angles_deg": self.plane_angles_deg.tolist(),
        }


def build_nodes(
    vertices: np.ndarray,
    beams: Sequence[Beam],
    vertex_normals: np.ndarray,
    valence: np.ndarray,
    *,
    tolerance_deg: float = 0.5,
) -> list[Node]:
    """The nodes of a structure, in vertex order, each with its :attr:`Node.type`.

    ``vertex_normals`` are unit surface normals, ``valence`` the number of mesh edges at each
    vertex.  Two nodes share a type when their valences and :meth:`Node.signature` agree
    within ``tolerance_deg`` (:func:`node_types`).  Vectorised per number of beams at a node.
    """
    if not beams:
        return []
    # every (beam, vertex) incidence, sorted by vertex
    inc_v = np.concatenate([b.vertices for b in beams])
    inc_b = np.repeat(np.arange(len(beams)), [len(b.vertices) for b in beams])
    inc_t = np.vstack([_tangents(b) for b in beams])
    normals = np.array([b.normal for b in beams])
    order = np.argsort(inc_v, kind="stable")
    inc_v, inc_b, inc_t = inc_v[order], inc_b[order], inc_t[order]
    verts, first, count = np.unique(inc_v, return_index=True, return_counts=True)
    names = [b.name for b in beams]
    planes = [(b.normal, b.offset) for b in beams]
    v = np.asarray(vertices, np.float64)
    nodes: list[Node] = []
    for c in np.unique(count[count >= 2]):
        sel = np.flatnonzero(count == c)
        rows = first[sel][:, None] + np.arange(c)  # (m, c) incidences of each node
        b = inc_b[rows]
        t = inc_t[rows]  # (m, c, 3)
        n = normals[b]  # (m, c, 3)
        i, k = np.triu_indices(int(c), 1)
        cos_t = np.clip(np.einsum("mpj,mpj->mp", t[:, i], t[:, k]), -1.0, 1.0)
        cos_p = np.clip(np.abs(np.einsum("mpj,mpj->mp", n[:, i], n[:, k])), 0.0, 1.0)
        vi = verts[sel]
        sin_tor = np.clip(np.abs(np.einsum("mcj,mj->mc", n, vertex_normals[vi])), 0.0, 1.0)
        angles = np.degrees(np.arccos(cos_t))
        plane_angles = np.degrees(np.arccos(cos_p))
        torsion = np.degrees(np.arcsin(sin_tor))
        b_rows = b.tolist()
        for r, vertex in enumerate(vi.tolist()):
            nodes.append(
                Node(
                    vertex=vertex,
                    position=v[vertex].copy(),
                    valence=int(valence[vertex]),
                    beams=tuple(names[j] for j in b_rows[r]),
                    planes=tuple(planes[j] for j in b_rows[r]),
                    tangents=t[r],
                    angles_deg=angles[r],
                    plane_angles_deg=plane_angles[r],
                    torsion_deg=torsion[r],
                )
            )
    nodes.sort(key=lambda node: node.vertex)
    types = node_types(nodes, tolerance_deg=tolerance_deg)
    return [replace(node, type=int(k)) for node, k in zip(nodes, types, strict=True)]


def node_types(nodes: Sequence[Node], *, tolerance_deg: float = 0.5) -> np.ndarray:
    """A type index per node: nodes with the same valence and number of beams whose
    signatures differ by at most ``tolerance_deg`` in every angle share one (greedy leader
    clustering in signature order: each node joins the closest type whose first node, its
    leader, is within tolerance, so a type spans at most ``tolerance_deg`` around it)."""
    out = np.full(len(nodes), -1, np.int64)
    groups: dict[tuple[int, int], list[int]] = {}
    for i, node in enumerate(nodes):
        groups.setdefault((node.valence, len(node.beams)), []).append(i)
    next_type = 0
    for key in sorted(groups):
        ids = np.asarray(groups[key], np.int64)
        sig = np.array([nodes[i].signature() for i in ids])
        order = np.lexsort(sig.T[::-1])
        leaders = np.empty_like(sig)
        leader_type = np.empty(len(ids), np.int64)
        n_leaders = 0
        for i in order:
            if n_leaders:
                dev = np.abs(leaders[:n_leaders] - sig[i]).max(axis=1)
                k = int(np.argmin(dev))
                if dev[k] <= tolerance_deg:
                    out[ids[i]] = leader_type[k]
                    continue
            leaders[n_leaders] = sig[i]
            leader_type[n_leaders] = next_type
            n_leaders += 1
            out[ids[i]] = next_type
            next_type += 1
    return out


def _tangents(beam: Beam) -> np.ndarray:
    """Unit tangents of a beam's edge at its vertices (central differences; one-sided at the
    ends of an open beam)."""
    p = beam.edge
    if beam.closed:
        d = np.roll(p, -1, axis=0) - np.roll(p, 1, axis=0)
    else:
        d = np.empty_like(p)
        d[1:-1] = p[2:] - p[:-2]
        d[0] = p[1] - p[0]
        d[-1] = p[-1] - p[-2]
    return d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)
