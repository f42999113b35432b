"""scenario layer (see the package docstring)."""
