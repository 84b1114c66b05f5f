"""cranectl: sway-free slewing of mobile telescopic cranes."""

__version__ = "0.1.0"
