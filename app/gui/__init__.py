"""The Qt window: worker, undo history, session, window shell, actions, and the modes.

:mod:`~app.gui.window` hosts the modes; each is a controller, an abstract view and a Qt panel
on the pattern of :mod:`~app.gui.modes` (:mod:`app.gui.pq`, :mod:`app.gui.funicular`,
:mod:`app.gui.pp90`).  :mod:`~app.gui.session` holds the project, :mod:`~app.gui.worker` runs
the jobs of :mod:`app.jobs`, :mod:`~app.gui.command` is ``planarlines gui`` and
:mod:`~app.gui.bench` its benchmark.  May import everything else of ``app``, ``solver`` and
``widgets``.
"""
