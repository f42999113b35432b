"""plots layer (see the package docstring)."""
