"""Reusable Qt widgets: the quality heatmap, weight sliders, the 3D viewport, plots, tables.

They take arrays and emit signals; they import neither ``solver`` nor ``app`` (checked by
import-linter).  :mod:`widgets.plotting` holds the Qt-free layer functions the viewport and the
off-screen scenes share.
"""
