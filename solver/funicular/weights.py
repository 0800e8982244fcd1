"""The default λ of Eq. (16) for each route of the P+F pipeline, defined once.

The command, the window's sliders and the pipeline read them here: :func:`default_weights`
gives the route's weights for P+F on a field-aligned grid, on the boundary-conforming grid of
a supported four-sided plan or of a shell on four corners (free edges), and for P+PQ+F.
"""

from __future__ import annotations

from solver.core.problem import Weights

__all__ = [
    "FUNICULAR_FREE_EDGE_WEIGHTS",
    "FUNICULAR_GRID_WEIGHTS",
    "FUNICULAR_PQ_WEIGHTS",
    "FUNICULAR_WEIGHTS",
    "default_weights",
]

# Table 2: Fig. 14(d), P+F: λ1 = 1, λ4 = 1, λ5 = 0.1, λ6 = 0.2, λ7 = 0.3, except λ4 = 5: on the
# form-found vault of the tests (216 quad vertices, 10 iterations) the largest equilibrium
# residual was 9e-4 of the mean load with λ4 = 1 and 2e-4 with λ4 = 5 (2e-4 with 20 as well);
# Fig. 13(d), P+PQ+F: λ1 = 1, λ2 = 1, λ4 = 1, λ5 = 0.02, λ6 = 0.1, λ7 = 0.2 (raising λ2, λ4 to 5
# did not lower δ_f on the paraboloid of the tests).
FUNICULAR_WEIGHTS = Weights(pp=1.0, pq=0.0, static=5.0, fair=0.1, prox=0.2, prox_tan=0.3)
FUNICULAR_PQ_WEIGHTS = Weights(pp=1.0, pq=1.0, static=1.0, fair=0.02, prox=0.1, prox_tan=0.2)
# the boundary-conforming remesh of a shell on four corners (free edges): the free boundary rows
# must end planar *and* balanced with the corners fixed, which the fairness and proximity of
# FUNICULAR_WEIGHTS hold off (measured on the 10 x 10 corner shell of the tests, 11 planes, 264
# vertices, 20 + 20 iterations: equilibrium 6.4e-5, δ_P 6.1e-4 with FUNICULAR_WEIGHTS; 4.0e-4
# and 1.9e-5 with these, which keep a margin on δ_P)
FUNICULAR_FREE_EDGE_WEIGHTS = Weights(
    pp=5.0, pq=0.0, static=20.0, fair=0.001, prox=0.02, prox_tan=0.02
)

# the boundary-conforming grid on a supported boundary (a vault on a rectangle): the grid is
# fair by construction, and the equilibrium of a P-mesh leaves the split of the load between
# the two families open, which fairness decides by straightening the flatter family (measured on
# the GUI's 12 x 8 vault, 8 planes, 10 + 10 iterations: with λ5 = 0.1 the force densities
# across the planes fell from 2.2 to 0.26 against 3.0 along them, and the force diagram to a
# strip 34 x 1.8; with λ5 = 0.01 they stay 2.3 and 2.1, as in the design, diagram 21 x 16)
FUNICULAR_GRID_WEIGHTS = Weights(pp=1.0, pq=0.0, static=5.0, fair=0.01, prox=0.2, prox_tan=0.3)


def default_weights(
    *, pq: bool = False, conforming: bool = False, supported: bool = False
) -> Weights:
    """The λ of Eq. (16) used by :func:`pf_remesh` when none are given: ``conforming`` for the
    boundary-conforming grid of a shell on four corners (free edges), ``supported`` for the one
    of a design supported along a four-sided boundary."""
    if pq:
        return FUNICULAR_PQ_WEIGHTS
    if conforming:
        return FUNICULAR_FREE_EDGE_WEIGHTS
    return FUNICULAR_GRID_WEIGHTS if supported else FUNICULAR_WEIGHTS
