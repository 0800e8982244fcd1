"""Files in and out (no Qt): surfaces, result files, the commands' input files, atomic writes.

:mod:`~app.io.surfaces` (OBJ, PLY, STL, OFF, VTK, VTP; PLY and STL read by
:mod:`~app.io.mesh_readers`, OBJ and OFF by :mod:`~app.io.text_meshes`, VTK and VTP by
:mod:`~app.io.vtk_files`; 3dm through :mod:`~app.io.rhino`, which also writes the fabrication
set's Rhino model), :mod:`~app.io.results` (mesh.obj,
polylines.json, report.json, forces.json), :mod:`~app.io.result_folder` (a result read back),
:mod:`~app.io.fabrication_files` (beams OBJ and DXF, panels and nodes JSON and CSV),
:mod:`~app.io.planes_file` (PLANES.json),
:mod:`~app.io.forces_files`, :mod:`~app.io.pp90_files`, :mod:`~app.io.figures` (the heatmap
PNG) and :mod:`~app.io.atomic`, the one atomic writer.  Imports ``solver``, never Qt or
:mod:`app.gui`.
"""
