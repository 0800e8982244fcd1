"""The planarlines application: the program, its commands and its window.

Split by what imports Qt: :mod:`app.cli` (the headless commands), :mod:`app.io` (files),
:mod:`app.project` (project state, files, autosave), :mod:`app.jobs` (the window's jobs, run in
a child process) and :mod:`app.scene` (the 3D layers) import neither PySide6 nor :mod:`app.gui`
(checked by import-linter); :mod:`app.gui` is the Qt window; :mod:`app.main` joins the commands
and the window into the ``planarlines`` program.  Everything here may import ``solver``,
``widgets`` (the GUI) and ``resources``.
"""
