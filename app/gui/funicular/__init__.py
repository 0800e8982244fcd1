"""The funicular mode (Section 3): controller, view and panel."""
