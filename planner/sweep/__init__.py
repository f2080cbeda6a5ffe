"""Sweeps: a family of planning cases (a grid or seeded random draws over key paths of a case),
solved on ``dask.distributed``, one row per case.

    table = planner.sweep("problems/benchmarks/p2_flexible_2r.yaml",
                          {"task.duration": {"linspace": [1.0, 3.0, 5]},
                           "task.goal.0": [1.2, 1.4]}, workers=2, out="results/sweeps/p2")

Each worker builds a problem once per distinct structure and re-solves it for the values that
do not change the structure (start, goal, duration, objective weights); see ``spec`` (the
sweep file), ``worker`` (one case), ``engine`` (the cluster, the chunks, the rows as they
finish), ``table`` (rows.jsonl, sweep.parquet, the manifest) and ``report`` (sweep.md).

``planner.sweep`` is this package and, called, the function ``sweep`` below: the package's
class is made callable so that ``import planner.sweep.engine`` (which binds ``planner.sweep``
to the package) cannot hide the function.
"""

from __future__ import annotations

import sys
import types
from pathlib import Path
from typing import Any


def sweep(case, vary: dict[str, Any], *, mode: Any = "grid", warm_start: str | None = None,
          workers: int | None = None, scheduler: str | None = None,
          out: str | Path | None = None):
    """Solve every case of ``case`` (a case file or a ``Case`` read from one) with ``vary``'s
    values (``{key.path: [values] | {linspace: [start, stop, count]}}``), ``mode`` ``"grid"``
    or ``{"random": n, "seed": s}``, ``warm_start`` ``None`` (the case's own) or
    ``"neighbour"``; on a local cluster of ``workers`` processes or the cluster at
    ``scheduler``. Returns the table (``pyarrow.Table``, one row per case by ``case_id``).

    With ``out``, the rows go to ``out/rows.jsonl`` as they finish, then ``sweep.parquet``,
    ``sweep.md`` and figures; a folder that already holds rows of this same sweep is resumed
    (its finished cases are not solved again), one of another sweep is an ``InputError``."""
    from planner.model.urdf import coordinate_names
    from planner.sweep.engine import Options, run_sweep
    from planner.sweep.spec import sweep_from_python

    definition = sweep_from_python(case, vary, mode, warm_start, coordinate_names)
    if workers is not None and workers < 1:
        from planner.errors import InputError

        raise InputError("must be at least 1", field="workers")
    options = Options(out=None if out is None else Path(out), workers=workers,
                      scheduler=scheduler, resume=True, quiet=not sys.stderr.isatty())
    return run_sweep(definition, options)


class _CallableModule(types.ModuleType):
    """``planner.sweep(...)`` calls ``sweep`` even where ``planner.sweep`` is this package."""

    def __call__(self, case, vary, **options: Any):
        return sweep(case, vary, **options)


sys.modules[__name__].__class__ = _CallableModule
