"""validation layer (see the package docstring)."""
