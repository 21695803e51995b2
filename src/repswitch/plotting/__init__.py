"""Plotting helpers (matplotlib), one module per kind of figure.

Figures use the paper's axes, time ranges and units (pixels, seconds) so that they can
be put side by side with the paper's figures.
"""
