"""The parts of a gain tuning (:func:`sidt.analysis.tune` puts them together): the search
space (:mod:`.space`), what a trial measures (:mod:`.measure`), the Optuna study and its
reproducible sampling (:mod:`.study`), running trials in this process or on Dask
(:mod:`.execute`), held-out verification (:mod:`.verify`), and the table, JSON, figures
and tuned scenario file (:mod:`.report`)."""

from .execute import RunStats, evaluate_trial, run_slots, start_executor
from .measure import OBJECTIVES, Settings, ensembles, measure, objective_values
from .space import CONSTRAINTS, GainRange, SearchSpace, build_space, parse_bounds
from .study import StudyStore, sample_slot
from .verify import compare_values, conditions_of, verify

__all__ = ["CONSTRAINTS", "OBJECTIVES", "GainRange", "RunStats", "SearchSpace", "Settings",
           "StudyStore", "build_space", "compare_values", "conditions_of", "ensembles",
           "evaluate_trial", "measure", "objective_values", "parse_bounds", "run_slots",
           "sample_slot", "start_executor", "verify"]
