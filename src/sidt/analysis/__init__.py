"""Analysis of problems and results: the reference optimum, practical-convergence verdicts,
ensembles of initial histories, empirical delay margins, ultimate bounds, the theorems'
conditions and gain tuning."""

from .bound import bound_scan
from .conditions import ConditionReport, check_conditions
from .ensembles import LabelledHistory, ball_histories
from .margin import MarginResult, delay_margin, margin_table
from .optimum import Optimum, find_optimum
from .tune import TuneResult, tune
from .verdict import Tolerances, Verdict, verdict

__all__ = ["ConditionReport", "LabelledHistory", "MarginResult", "Optimum", "Tolerances", "TuneResult",
           "Verdict",
           "ball_histories", "bound_scan", "check_conditions", "delay_margin", "find_optimum",
           "margin_table", "tune", "verdict"]
