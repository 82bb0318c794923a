"""Handbook and empirical estimates of opening loads, beside the inflation model: the
staged drag-area growth of :mod:`pipeline.handbook.staged_drag_area` (a cross-check of
reefed stages)."""
