"""Section 4 of the paper: PP+90° meshes (imports :mod:`solver.core` only, never P+PQ).

Wunderlich surfaces (Sec. 4.1), the propagation algorithm (Sec. 4.2.1), the smooth network of
splines (Fig. 25) and the generator edit under planarity and orthogonality (Sec. 4.2); the beams
of the supporting structure (Fig. 24) are :mod:`solver.fabrication`'s, as for every result.
"""
