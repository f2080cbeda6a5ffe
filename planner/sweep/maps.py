"""``planner map --workers N | --scheduler ADDRESS``: the coupling maps' grid in contiguous
chunks of points, each computed on a Dask worker (its system built once per worker), then put
back together in grid order; the same numbers as ``planner.theory.maps.coupling_maps``."""

from __future__ import annotations

import time

import numpy as np

from planner.case import Case
from planner.model.urdf import build_system
from planner.sweep.engine import dask_client, worker_slots
from planner.sweep.worker import worker_plugin
from planner.theory.maps import (
    MAP_FIELDS,
    CouplingMaps,
    assemble_maps,
    grid_points,
    map_axes,
    map_points,
)

CHUNKS_PER_WORKER = 4  # so that a slow worker does not hold the end back


def map_chunk(case: Case, joints: tuple[str, str], q0: np.ndarray, p0: np.ndarray,
              points: np.ndarray) -> dict[str, np.ndarray]:
    """The maps' quantities at ``points`` on this worker (one thread)."""
    key = ("map-system", case.model_dump_json())
    system, _ = worker_plugin().cached(key, lambda: build_system(case))
    return map_points(system, q0, p0, joints, points, threads=1)


def distributed_maps(case: Case, joints: tuple[str, str], grid: int, q0: np.ndarray,
                     p0: np.ndarray, *, workers: int | None = None,
                     scheduler: str | None = None, verbose: bool = False) -> CouplingMaps:
    """``coupling_maps`` over ``grid`` x ``grid`` points, computed in chunks on a cluster."""
    start = time.perf_counter()
    axes = map_axes(build_system(case), joints, grid)
    points = grid_points(axes)
    with dask_client(workers, scheduler, verbose) as client:
        pieces = np.array_split(points, min(len(points),
                                            CHUNKS_PER_WORKER * worker_slots(client)))
        shared = client.scatter(case, broadcast=True, hash=False)
        futures = [client.submit(map_chunk, shared, tuple(joints), q0, p0, piece,
                                 key=f"planner-map-{index}-{time.time_ns()}")
                   for index, piece in enumerate(pieces)]
        results = client.gather(futures)
    values = {name: np.concatenate([part[name] for part in results]) for name in MAP_FIELDS}
    return assemble_maps(tuple(joints), axes, values, time.perf_counter() - start)
