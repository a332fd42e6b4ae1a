"""Shared by the benchmarks: run Python code in a fresh interpreter, read its JSON line."""

from __future__ import annotations

import json
import subprocess
import sys
import time


def run_json_child(code: str, env: dict, timeout: float) -> dict:
    """Run ``code`` with ``python -c`` in ``env``; return the JSON object on its last stdout
    line plus ``process_s`` (the child's wall time), or ``{"error": ...}``."""
    t0 = time.perf_counter()
    try:
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                             text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"error": f"timed out after {timeout:g} s"}
    total = time.perf_counter() - t0
    if out.returncode != 0:
        return {"error": (out.stderr.strip().splitlines() or ["failed"])[-1]}
    res = json.loads(out.stdout.strip().splitlines()[-1])
    res["process_s"] = total
    return res
