"""Section 2 of the paper: P+PQ rationalisation of a given surface (imports :mod:`solver.core`).

Curvature by jet fitting, conjugate directions, the (d, θ) quality map of vertical planes, the
asymptotic net, the plane choice with its warnings, the conjugate field, field-aligned
remeshing, and :mod:`solver.pq.pipeline`, the one P+PQ pipeline the command and the window run.
"""
