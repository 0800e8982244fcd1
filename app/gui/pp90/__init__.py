"""The PP+90° mode (Section 4): controller, view and panel."""
