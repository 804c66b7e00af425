"""Colour-region camera tracker: per-object features from RGB-D frames (see tracker.py)."""
