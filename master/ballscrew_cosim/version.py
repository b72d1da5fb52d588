"""The distribution's version, defined once (pyproject.toml reads it: ``dynamic = ["version"]``)."""

__version__ = "0.1.0"
