"""Errors raised by the run-log package."""

from __future__ import annotations

from quad_vtol.errors import QuadVtolError


class LogError(QuadVtolError):
    """A run log could not be written or read (I/O problem, not an MCAP file, ...).

    The message always names the file concerned.
    """
