"""Exceptions raised by sidt.

Every user mistake raises a :class:`ConfigError` whose message names the offending field and
says how to fix it; failures that happen while integrating (a violated model assumption at a
given time) raise :class:`SimulationError`.  Both derive from :class:`SidtError`, so callers
(and the command line) can catch everything sidt raises in one clause.
"""

from __future__ import annotations

__all__ = ["SidtError", "ConfigError", "SimulationError"]


class SidtError(Exception):
    """Base class of every exception sidt raises on purpose."""


class ConfigError(SidtError, ValueError):
    """A user-supplied value is invalid; the message names the field and the fix."""


class SimulationError(SidtError, RuntimeError):
    """The model became invalid during a run (e.g. the input gain ``g`` reached zero)."""
