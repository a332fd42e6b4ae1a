"""Distributed controllers.

Each controller is a frozen dataclass of gains (``params()`` gives the parameter vector the
kernel passes on, starting with the controller code) plus a compiled law reached through
the ``feedback`` hook of :mod:`sidt.controllers._dispatch`.  Adding a controller is adding
one such module and one branch in the dispatch.
"""

from .sidt import SIDT

__all__ = ["SIDT"]
