"""Models written as expressions: safe parsing, symbolic derivatives, cached compiled code.

* :mod:`~sidt.expressions.safe` — expression text to a checked tree (a whitelist; nothing
  is evaluated);
* :mod:`~sidt.expressions.symbolic` — sympy expressions from checked trees, derivatives,
  printing as code;
* :mod:`~sidt.expressions.codegen` — the Python source of a model's module;
* :mod:`~sidt.expressions.cache` — that module on disk, named by its hash, imported from
  there, and found again by the model's description without sympy;
* :mod:`~sidt.expressions.models` — the :class:`sidt.plants.Plant` and
  :class:`sidt.costs.Costs` objects (:func:`sidt.plants.expression`,
  :func:`sidt.costs.expression`).
"""

from .models import Expression

__all__ = ["Expression"]
