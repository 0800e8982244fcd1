"""The mathematics of planarlines, in subpackages by the paper's sections.

* :mod:`solver.core` — meshes, surfaces, plane families, metrics, the equilibrium convention,
  the optimiser of Section 5 and its energies; imports no other part of ``solver``;
* :mod:`solver.pq` — Section 2, P+PQ rationalisation; imports :mod:`solver.core`;
* :mod:`solver.funicular` — Section 3, P+F and P+PQ+F; imports :mod:`solver.pq` and
  :mod:`solver.core`;
* :mod:`solver.pp90` — Section 4, PP+90°; imports :mod:`solver.core` only.

Only numpy, scipy and libigl are imported here, never Qt, VTK, pyvista, ``app`` or ``widgets``
(checked by import-linter in the test command).
"""

__version__ = "0.1.0"
