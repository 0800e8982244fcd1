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
========================  ===========================  =========
"""

from .base import Layout, Term
from .equilibrium import Equilibrium
from .face_planarity import FacePlanarity
from .fairness import Fairness
from .handles import Handles
from .orthogonality import Orthogonality
from .polyline_planarity import PolylinePlanarity
from .proximity import Proximity, ReferenceSurface, TangentProximity

__all__ = [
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
