"""Analysis of problems and results: the reference optimum and final-window metrics."""

from .optimum import Optimum, find_optimum

__all__ = ["Optimum", "find_optimum"]
