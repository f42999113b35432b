"""Command-line interface (placeholder; filled in by the CLI work)."""


def main(argv=None) -> int:
    """Entry point of the ``reactionless`` command."""
    return 0
