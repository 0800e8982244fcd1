"""Energy terms of the constrained optimiser (paper Section 5.1), one module per term.

========================  ===========================  =========
module                    term                         equation
========================  ===========================  =========
polyline_planarity        E_PP, planar polylines       (8)
face_planarity            E_PQ, planar faces           (9)
orthogonality             E_orth, equal diagonals      (10)
equilibrium               E_static, vertical loads     (11)
fairness                  E_fairness                   (12)–(13)
proximity                 E_prox, E_prox_tan           (14)–(15)
handles                   handle targets (editing)     —
boundary                  boundary vertices on the     —
                          design's boundary curves
spacing                   edges kept past a floor      —
========================  ===========================  =========
"""

from solver.core.energies.base import Layout, Term
from solver.core.energies.boundary import BoundaryCurve, curve_sides
from solver.core.energies.equilibrium import Equilibrium
from solver.core.energies.face_planarity import FacePlanarity
from solver.core.energies.fairness import Fairness
from solver.core.energies.handles import Handles
from solver.core.energies.orthogonality import Orthogonality
from solver.core.energies.polyline_planarity import PolylinePlanarity
from solver.core.energies.proximity import Proximity, ReferenceSurface, TangentProximity
from solver.core.energies.spacing import EdgeSpacing

__all__ = [
    "BoundaryCurve",
    "curve_sides",
    "EdgeSpacing",
    "Equilibrium",
    "FacePlanarity",
    "Fairness",
    "Handles",
    "Layout",
    "Orthogonality",
    "PolylinePlanarity",
    "Proximity",
    "ReferenceSurface",
    "TangentProximity",
    "Term",
]
