"""The thesis's rule-based commands (chapter 4): position change, B-spline, speed change, and
the selection of Fig 4.18."""
