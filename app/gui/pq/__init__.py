"""The P+PQ mode (Section 2): controller (with its edits), view, panel and its 3D scene."""
