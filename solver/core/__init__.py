"""What every section of the paper shares (imports no other part of ``solver``).

:mod:`~solver.core.mesh` (QuadMesh and its polyline families), :mod:`~solver.core.surface`
(TriangleSurface), :mod:`~solver.core.planes` (PlaneFamily), :mod:`~solver.core.metrics` (δ_f,
δ_P, distances, Sec. 5.2), :mod:`~solver.core.angles` (midline angles, Fig. 16),
:mod:`~solver.core.equilibrium` (the convention of Eq. 3), the optimiser of Section 5
(:mod:`~solver.core.problem`, :mod:`~solver.core.optimize`, :mod:`~solver.core.linalg`, one
energy term a module in :mod:`solver.core.energies`), :mod:`~solver.core.stages` (Stage and
drain() for the pipelines' generators) and :mod:`~solver.core.errors`.
"""
