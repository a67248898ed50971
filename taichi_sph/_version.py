"""The package version, in one module that imports nothing (pyproject.toml gives the same;
tests/test_readme.py checks that they agree)."""

__version__ = "0.1.0"
