"""The package version: the one source (pyproject reads it, JSON outputs carry it)."""

__version__ = "0.1.0"
