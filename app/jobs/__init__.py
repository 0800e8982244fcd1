"""The window's jobs, run in a child process (no Qt): one module per mode, and the child.

A job is a picklable zero-argument callable returning the generator of a pipeline
(:mod:`~app.jobs.pq`, :mod:`~app.jobs.funicular`, :mod:`~app.jobs.pp90`);
:mod:`~app.jobs.child` runs it in the child process.  Imports ``solver``, never Qt or
:mod:`app.gui`, so the child never loads the window.
"""
