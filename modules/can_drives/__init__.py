"""Emulated CAN drives as their own module (see module.py)."""
