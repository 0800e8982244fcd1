"""The 3D scenes (no Qt): layers as data, and the one scene builder.

:mod:`~app.scene.layers` turns arrays into layers, :mod:`~app.scene.render` puts them on the
window's viewport or on an off-screen plotter (the commands' screenshots),
:mod:`~app.scene.structures` builds the funicular mode's tubes, arrows and diagrams.  Imports
pyvista, ``solver`` and the Qt-free :mod:`widgets.plotting`, never Qt or :mod:`app.gui`.
"""
