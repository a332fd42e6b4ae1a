"""The built-in model families, each formula written once (one module per family).

Plants: :mod:`~sidt.families.paper`, :mod:`~sidt.families.single_integrator`,
:mod:`~sidt.families.linear`.  Costs: :mod:`~sidt.families.quadratic_scalar` (Table I),
:mod:`~sidt.families.table2` (Table II), :mod:`~sidt.families.quadratic`.  Each module has
its :class:`~sidt.families.base.Family` declaration (``FAMILY``) and compiled scalar (or
row) functions; :mod:`sidt.families.dispatch` and :mod:`sidt._model_hooks` select them by
family code for the kernels.
"""

from .base import Family
from .dispatch import COSTS, PLANTS

__all__ = ["Family", "PLANTS", "COSTS"]
