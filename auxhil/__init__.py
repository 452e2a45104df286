"""auxhil: HiL simulator daemon for an engine's belt-driven auxiliary devices."""

__version__ = "0.1.0"
