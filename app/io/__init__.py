"""Files in and out (no Qt): surfaces, result files, the commands' input files, atomic writes.

:mod:`~app.io.surfaces` (OBJ, PLY, STL, OFF, VTK, VTP), :mod:`~app.io.results` (mesh.obj,
polylines.json, report.json, forces.json), :mod:`~app.io.planes_file` (PLANES.json),
:mod:`~app.io.forces_files`, :mod:`~app.io.pp90_files`, :mod:`~app.io.figures` (the heatmap
PNG) and :mod:`~app.io.atomic`, the one atomic writer.  Imports ``solver``, never Qt or
:mod:`app.gui`.
"""
