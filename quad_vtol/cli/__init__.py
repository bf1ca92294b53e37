"""The ``quad-vtol`` command line: :func:`main` and one module per verb (the only layer that
prints and exits)."""

from quad_vtol.cli.main import main

__all__ = ["main"]
