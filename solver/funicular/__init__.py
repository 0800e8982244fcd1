"""Section 3 of the paper: funicular meshes, P+F and P+PQ+F (imports :mod:`solver.pq`, core).

Force densities and form-finding, the Airy stress surface, the reciprocal force diagram, the
design's forces, the projection between the design and its Airy surface, the remeshing routes,
the P+F pipeline (:mod:`solver.funicular.pipeline`, one options record), its report and
default λ per route, and the self-Airy paraboloids of Fig. 12.
"""
