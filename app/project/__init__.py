"""The project (no Qt): its state, the modes' states, its files and their migrations, autosave.

:mod:`~app.project.state` (ProjectState, the one list of modes), :mod:`~app.project.mode_states`
(the funicular and PP+90° layouts and their checks), :mod:`~app.project.files` (the versioned
zip), :mod:`~app.project.archive` (its reading within limits: sizes from the zip directory
before inflating, only referenced arrays, regular files only, bounded JSON),
:mod:`~app.project.migrations`, :mod:`~app.project.autosave` (damaged autosaves are set aside,
never block the start).  Imports ``solver`` and
:mod:`app.io`, never Qt or :mod:`app.gui`.
"""
