"""What every kernel writes per batch member: the status codes and the layout of the stats
vector that :func:`sidt.simulate` reads."""

from __future__ import annotations


STATUS_OK = 0
STATUS_DIVERGED = 1
STATUS_SINGULAR = 2

# layout of the per-member stats vector
S_STATUS, S_FAIL_STEP, S_FAIL_NODE, S_SAVED, S_WIN_COUNT, S_MAX_CONS, S_MAX_UB, S_SUM_COST, \
    S_LAST_STEP, S_EFFORT = range(10)
N_STATS = 10

