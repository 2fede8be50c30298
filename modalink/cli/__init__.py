"""The command line: argument parsing only; every verb calls the library."""

from modalink.cli.main import main

__all__ = ["main"]
