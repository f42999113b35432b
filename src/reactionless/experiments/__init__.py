"""experiments layer (see the package docstring)."""
