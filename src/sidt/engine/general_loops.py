"""Which of the general kernel's member loops runs a batch, and composed with what.

:func:`member_loop_name` names the variant (mode, located kinks, ``full`` for per-node
delays and the predictor law); :func:`kernel_for` composes it with the problem's law and
its two families (or binds user callables); :func:`supports` says why the kernel cannot run
a batch.  The loops themselves are in :mod:`sidt.engine.general`.
"""

from __future__ import annotations

import numpy as np

from .._model_hooks import cost_values, plant_f, plant_g
from ..controllers.sidt import SIDT_LAW
from ..errors import ConfigError
from . import general
from .compose import composed_models, for_models

__all__ = ["member_loop_name", "needs_full_loop", "supports", "kernel_for", "ADAPTIVE_LOOP",
           "ADAPTIVE_NODES_LOOP"]

#: the variants by (kinks, full): see member_loop_name
_VARIANT_SUFFIX = {(False, False): "_plain", (True, False): "_kinks", (False, True): "_full",
                   (True, True): "_full"}


def member_loop_name(mode: str, kinks: bool, full: bool = False) -> str:
    """The member loop for ``mode`` (``"members"`` or ``"nodes"``), located kinks, and
    ``full``: per-node or per-edge delays or the predictor law (whose loops never locate
    kinks)."""
    suffix = _VARIANT_SUFFIX[bool(kinks), bool(full)]
    if mode == "nodes":
        return "_run_member_nodes" + ("" if suffix == "_plain" else suffix)
    return "_run_member" + suffix


def needs_full_loop(problems) -> bool:
    """Whether a batch needs the ``full`` member loops (:func:`member_loop_name`)."""
    from ..controllers.sidt_predictor import PREDICTOR_LAW

    return any(p.hetero or p.controller.law.root is PREDICTOR_LAW for p in problems)


def supports(problems) -> str | None:
    """Why the general kernel cannot run this batch, or None when it can.

    It runs every law of :data:`sidt.controllers._dispatch.LAWS`, the built-in plant and
    cost families of :mod:`sidt._model_hooks` (their compiled hooks dispatch on the family
    code) and user callables; anything else is refused here, never run as another family.
    """
    from .._model_hooks import COST_CODES, PLANT_CODES
    from ..controllers._dispatch import LAWS

    for b, p in enumerate(problems):
        if p.controller.law.root not in LAWS:
            return (f"problems[{b}]: the general kernel has no compiled law for controller "
                    f"{p.controller.name!r} (law {p.controller.law.name!r})")
        for what, model, codes in (("plant", p.plant, PLANT_CODES), ("costs", p.costs, COST_CODES)):
            if model.family is not None:
                continue  # (composed with the family's formulas: sidt.engine.compose)
            if model.builtin and (model.name not in codes or np.any(
                    model.params[:, 0] != codes[model.name])):
                return (f"problems[{b}]: the {what} family {model.name!r} is not one the "
                        f"general kernel's hooks implement ({', '.join(codes)}) nor a user "
                        "callable")
    return None


#: the error-controlled loop (method bs23, :mod:`sidt.engine.adaptive`), and its
#: node-parallel variant
ADAPTIVE_LOOP = "_run_member_adaptive"
ADAPTIVE_NODES_LOOP = "_run_member_nodes_adaptive"

_KERNEL_FUNCTIONS = ("_accumulate", "_start_outputs", "_kink_fn", "_find_kinks", "eval_feedback",
                     "_stage", "_emit_grid", ADAPTIVE_LOOP,
                     *(member_loop_name(mode, kinks, full) for mode in ("members", "nodes")
                       for kinks, full in ((False, False), (True, False), (False, True))))


def _loop_module(entry: str):
    """The module that defines the compiled ``entry``."""
    if entry in (ADAPTIVE_LOOP, ADAPTIVE_NODES_LOOP):
        from . import adaptive

        return adaptive
    return general


def kernel_for(plant, costs, entry="_run_member_plain", law=None):
    """The compiled ``entry`` (a member loop, :func:`member_loop_name`, the error-controlled
    loops :data:`ADAPTIVE_LOOP` and :data:`ADAPTIVE_NODES_LOOP`, or ``"eval_feedback"``)
    for ``plant``, ``costs`` and ``law`` (default: the SIDT law).

    For built-in families and families of scalar formulas it is the loop composed with the
    law's feedback (:func:`sidt.controllers._dispatch.hooks_for`: it compiles that law
    alone), the formulas of those families and the terms of a law variant
    (:func:`sidt.engine.compose.for_models`, cached on disk).  For Python callables it is a
    copy whose hooks are the user's compiled callables (compiled once per process; member
    loops of the ``members`` mode only), running every law by its code."""
    variant = law is not None and law.base is not None
    if (plant.builtin and costs.builtin) or composed_models(plant, costs):
        # built-in families, families of scalar formulas: the loop composed with the law's
        # hooks and the families' formulas (it compiles that law and those families alone)
        from .._model_hooks import for_families
        from ..controllers._dispatch import hooks_for

        root = (law or SIDT_LAW).root
        fams = (plant.name if plant.builtin else None, costs.name if costs.builtin else None)
        tag = "_".join([f"l{root.name}", *(f for f in fams if f is not None)])
        called = not entry.startswith("_run_member_nodes")  # (serial node loops)
        return for_models(getattr(_loop_module(entry), entry), plant, costs, law,
                          hooks=hooks_for(root, called),
                          hooks_tag=tag.replace("-", "_"), leaves=for_families(*fams))
    for what, model in (("plant", plant), ("costs", costs)):
        if model.family is not None and model.expression is None:
            raise ConfigError(f"the {what} are a family of scalar formulas and the other "
                              "model Python callables: give both in one of the two forms")
    if variant:
        raise ConfigError(f"the law {law.name!r} (a variant of {law.root.name!r}) runs with "
                          "built-in families or families of scalar formulas, not with Python "
                          "callables")
    # user callables: the members loops only
    if entry == ADAPTIVE_NODES_LOOP:
        entry = ADAPTIVE_LOOP
    elif entry.startswith("_run_member_nodes"):
        entry = member_loop_name("members", entry.endswith("_kinks"), entry.endswith("_full"))
    from .specialize import specialize
    from ..controllers import _dispatch, sidt as sidt_mod

    hooks = {
        "plant_f": plant.f if not plant.builtin else plant_f,
        "plant_g": plant.g if not plant.builtin else plant_g,
        "cost_values": costs.value if not costs.builtin else cost_values,
        "cost_grad": costs.grad if not costs.builtin else None,
    }
    if hooks["cost_grad"] is None:
        from .._model_hooks import cost_grad as builtin_grad

        hooks["cost_grad"] = builtin_grad
    from . import adaptive, general_kinks

    names = {**vars(general_kinks), **vars(general), **vars(adaptive)}
    funcs = [names[name] for name in _KERNEL_FUNCTIONS]
    from . import hetero as hetero_mod
    from ..controllers import pi_consensus as pi_mod, zero_gradient_sum as zgs_mod

    # every compiled function that calls a model hook, directly or through another one
    from ..controllers import sidt_predictor as pred_mod

    funcs += [_dispatch.feedback, _dispatch.controller_state_rhs, sidt_mod.sidt_feedback,
              pred_mod.predict_state,
              pi_mod.pi_feedback, zgs_mod.zgs_feedback, hetero_mod.hetero_feedback]
    return specialize(funcs, hooks, entry)
