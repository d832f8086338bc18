"""The ``rimless`` command line."""

from rimless.cli.main import main

__all__ = ["main"]
