"""What the benchmarks share: the machine they ran on, a solve in a fresh process."""

from __future__ import annotations

import json
import os
import platform
import re
import sys
import time
from pathlib import Path

from planner.interrupts import run_child, temporary_directory
from planner.version import __version__


def machine() -> dict:
    """The machine and the versions a benchmark ran with."""
    import casadi
    import pinocchio

    return {"host": platform.node(), "cpu": platform.processor() or platform.machine(),
            "cores": os.cpu_count(), "python": platform.python_version(),
            "planner": __version__, "casadi": casadi.__version__,
            "pinocchio": pinocchio.__version__, "date": time.strftime("%Y-%m-%d")}


def fresh_process(args: list[str], timeout: float = 7200) -> tuple[float, dict | None, str]:
    """Run ``python ARGS`` in a fresh process with an empty compile cache: (wall time, the JSON
    object its last output line holds or None, the last line of its errors). A compile the
    process left running in the background (``codegen.compile_in_background``) is waited for,
    so that it does not run into the next measurement; its time after the process ended is
    the JSON's ``background_compile_s``."""
    with temporary_directory() as cache:  # both removed and killed by an interrupt
        env = {**os.environ, "PLANNER_CACHE": str(cache)}
        start = time.perf_counter()
        out = run_child([sys.executable, *args], env=env, text=True, timeout=timeout)
        wall = time.perf_counter() - start
        background = _wait_for_background_compiles(cache)
    if out.returncode != 0:
        return wall, None, out.stderr.strip().splitlines()[-1] if out.stderr.strip() else "?"
    result = json.loads(out.stdout.strip().splitlines()[-1])
    if background is not None:
        result["background_compile_s"] = background
    return wall, result, ""


def _wait_for_background_compiles(cache: Path, timeout: float = 900.0) -> float | None:
    """Seconds until no compile is pending in ``cache`` (None: none was)."""
    start = time.perf_counter()
    if not any(cache.rglob("*.pending")):
        return None
    while any(cache.rglob("*.pending")) and time.perf_counter() - start < timeout:
        time.sleep(0.1)
    return time.perf_counter() - start


class Uncached(dict):
    """A problem's cache that keeps no warm start (``Problem(cache=Uncached())``): every repeat
    computes its warm start from scratch, the reactionless path included; what the gate keeps
    by task (the baseline's replay, timed with the replay) it still keeps."""

    def __setitem__(self, key, value) -> None:
        if not (isinstance(key, tuple) and key and key[0] == "reactionless"):
            super().__setitem__(key, value)


TIMING_LINE = re.compile(r"^\s*(\S[^.:]*?)\.*:\s+[\d.]+ \(sys:\s+[\d.]+ wall:\s+([\d.]+)\)")


def ipopt_timing(text: str) -> dict[str, float]:
    """IPOPT's timing statistics (``print_timing_statistics``), wall seconds by name."""
    out = {}
    for line in text.splitlines():
        match = TIMING_LINE.match(line)
        if match:
            out[match.group(1).strip()] = float(match.group(2))
    return out
