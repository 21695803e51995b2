"""repswitch: repetitive control with a switching law for breathing compensation."""
__version__ = "0.1.0"
