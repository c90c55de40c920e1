"""The command line: `plasterbench` (argument parsing only; the work is in generator.api)."""

from generator.cli.app import main

__all__ = ["main"]
