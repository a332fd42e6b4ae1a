"""The parts of a gain tuning (:func:`sidt.analysis.tune` puts them together): the search
space (:mod:`.space`), what a trial measures (:mod:`.measure`), the Optuna study and its
reproducible sampling (:mod:`.study`), running trials in this process or on Dask
(:mod:`.execute`), held-out verification (:mod:`.verify`), and the table, JSON, figures
and tuned scenario file (:mod:`.report`)."""

from __future__ import annotations

from .._lazy import lazy_names

#: public name -> its module (imported when the name is first used: the command line
#: builds its parser without loading numpy, numba or Optuna)
_WHERE = {"RunStats": "execute", "evaluate_trial": "execute", "run_slots": "execute",
          "start_executor": "execute", "OBJECTIVES": "measure", "Settings": "measure",
          "ensembles": "measure", "measure": "measure", "objective_values": "measure",
          "CONSTRAINTS": "space", "GainRange": "space", "SearchSpace": "space",
          "build_space": "space", "parse_bounds": "space", "StudyStore": "study",
          "sample_slot": "study", "compare_values": "verify", "conditions_of": "verify",
          "verify": "verify"}

__all__ = sorted(_WHERE)


__getattr__, __dir__ = lazy_names(__name__, _WHERE, globals())
