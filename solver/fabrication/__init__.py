"""Fabrication: beams, panels, nodes and the shading study, from any result's mesh and planes.

The step from a mesh with planar parameter lines to a building (paper Sec. 1.1.2, Figs. 22,
24, 25): every planar polyline (or planar piece) becomes a beam lying exactly in its plane
(:mod:`.beams`), every face a flat panel with its outline (:mod:`.panels`), every vertex where
beams meet a node with its angles and torsion (:mod:`.nodes`), and the beams' shadows on the
ground for sun positions of a day (:mod:`.shading`).

Works on raw arrays (vertices ``(n, 3) float64`` and faces as polygons of any size, since
trimmed boundaries hold triangles and pentagons), so it serves every section's results alike;
imports :mod:`solver.core` only.
"""
