"""The mathematics of planarlines: meshes, curvature, fields, remeshing, energies, optimisation.

Only numpy, scipy and libigl are imported here (checked by import-linter in the test command).
"""

__version__ = "0.1.0"
