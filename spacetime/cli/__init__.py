"""The `spacetime` command line: `main` parses the arguments and runs one command."""

from spacetime.cli.commands import main

__all__ = ["main"]
