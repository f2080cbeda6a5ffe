"""``planner map``: coupling and compensability over a grid of two joints.

Over a grid of two active joints (the others at the case's start configuration, the passive
coordinates as given, zero from the CLI: the undeflected, unmoved base) this evaluates,
vectorized (``Function.map`` over the grid, then the formulation's batched forms):

- the dynamic-coupling index (38), ``1 / prod sv(H_p^-1 H_pq)``;
- the compensability index (36), ``1 / prod sv(J_m^+ J_e)`` on the selected components, and
  the set where the range condition (35) fails;
- the dimension of the reaction null space, ``n - rank(H_pq)``;
- the smallest singular value of the generalized Jacobian (14) on the selected components.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from planner.interrupts import atomic_path
from planner.model.symbolic import EquationsOfMotion
from planner.model.system import PartitionedSystem
from planner.theory import formulation as fm


@dataclass
class CouplingMaps:
    joints: tuple[str, str]
    axes: tuple[np.ndarray, np.ndarray]  # rad
    coupling_index: np.ndarray  # (38), shape (len(axes[0]), len(axes[1]))
    compensability_index: np.ndarray  # (36)
    range_condition: np.ndarray  # bool: (35) holds
    range_residual: np.ndarray
    null_space_dimension: np.ndarray  # int
    jacobian_min_singular_value: np.ndarray
    time_s: float

    def save(self, path: str | Path) -> Path:
        """Write the maps as an ``.npz`` archive at exactly ``path``, atomically."""
        path = Path(path)
        with atomic_path(path) as temporary, temporary.open("wb") as handle:
            np.savez(handle, joints=np.array(self.joints), axis_0=self.axes[0],
                     axis_1=self.axes[1], coupling_index=self.coupling_index,
                     compensability_index=self.compensability_index,
                     range_condition=self.range_condition, range_residual=self.range_residual,
                     null_space_dimension=self.null_space_dimension,
                     jacobian_min_singular_value=self.jacobian_min_singular_value)
        return path


def _grid_function(system) -> ca.Function:
    """(p, q) -> H_p, H_pq, J_p, J_q, J_hat: one function, mapped over the grid."""
    eq, f = EquationsOfMotion.of(system), fm.Formulation.of(system)
    H_p, H_pq, _ = eq.mass_matrix(eq.p, eq.q)
    J_p, J_q = eq.jacobians(eq.p, eq.q)
    J_hat = f.generalized_jacobian(eq.p, eq.q)
    return ca.Function("grid", [eq.p, eq.q], [H_p, H_pq, J_p, J_q, J_hat])


def map_axes(system: PartitionedSystem, joints: tuple[str, str], grid: int = 50,
             ranges=None) -> tuple[np.ndarray, np.ndarray]:
    """The grid values of the two joints: ``grid`` points over their limits (else +-pi), or
    over ``ranges``."""
    limits = system.active_limits()
    axes = []
    for k in (system.active.index(name) for name in joints):
        lo, hi = limits["lower"][k], limits["upper"][k]
        lo = lo if np.isfinite(lo) else -np.pi
        hi = hi if np.isfinite(hi) else np.pi
        if ranges is not None:
            lo, hi = ranges[len(axes)]
        axes.append(np.linspace(lo, hi, grid))
    return axes[0], axes[1]


MAP_FIELDS = ("coupling_index", "compensability_index", "range_condition", "range_residual",
              "null_space_dimension", "jacobian_min_singular_value")


def map_points(system: PartitionedSystem, q0: np.ndarray, p0: np.ndarray,
               joints: tuple[str, str], values: np.ndarray, threads: int = 2
               ) -> dict[str, np.ndarray]:
    """The maps' quantities (``MAP_FIELDS``) at points of the two joints' plane (``values``:
    count x 2), the other coordinates at ``q0``, ``p0``; ``threads`` for the mapped function."""
    i, j = (system.active.index(name) for name in joints)
    values = np.atleast_2d(np.asarray(values, dtype=float))
    count = len(values)
    Q = np.repeat(np.asarray(q0, dtype=float)[:, None], count, axis=1)
    Q[i], Q[j] = values[:, 0], values[:, 1]
    P = np.repeat(np.asarray(p0, dtype=float)[:, None], count, axis=1)
    function = _grid_function(system)
    mapped = function.map(count, "thread", threads) if threads > 1 else function.map(count)
    m, n = system.m, system.n
    H_p, H_pq, J_p, J_q, J_hat = (np.array(o) for o in mapped(P, Q))
    # horizontally concatenated blocks -> stacks (count, rows, cols)
    H_p = H_p.reshape(m, count, m).transpose(1, 0, 2)
    H_pq = H_pq.reshape(m, count, n).transpose(1, 0, 2)
    rows = system.component_rows
    J_p = J_p.reshape(6, count, m).transpose(1, 0, 2)[:, rows]
    J_q = J_q.reshape(6, count, n).transpose(1, 0, 2)[:, rows]
    J_hat = J_hat.reshape(6, count, n).transpose(1, 0, 2)[:, rows]
    compensability = fm.compensability_batch(J_q, J_p)
    return {"coupling_index": fm.coupling_index_batch(H_p, H_pq),
            "compensability_index": compensability.index,
            "range_condition": compensability.holds,
            "range_residual": compensability.residual,
            "null_space_dimension": fm.null_space_dimension_batch(H_pq),
            "jacobian_min_singular_value": np.linalg.svd(J_hat, compute_uv=False).min(axis=1)}


def grid_points(axes: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """The grid's points (count x 2), the first joint's index slowest."""
    A0, A1 = np.meshgrid(axes[0], axes[1], indexing="ij")
    return np.column_stack([A0.ravel(), A1.ravel()])


def assemble_maps(joints: tuple[str, str], axes: tuple[np.ndarray, np.ndarray],
                  values: dict[str, np.ndarray], time_s: float) -> CouplingMaps:
    """The maps from the quantities at every grid point (``grid_points`` order)."""
    shape = (len(axes[0]), len(axes[1]))
    return CouplingMaps(joints=tuple(joints), axes=(axes[0], axes[1]), time_s=time_s,
                        **{name: np.asarray(values[name]).reshape(shape)
                           for name in MAP_FIELDS})


def coupling_maps(system: PartitionedSystem, q0: np.ndarray, p0: np.ndarray,
                  joints: tuple[str, str], grid: int = 50, ranges=None) -> CouplingMaps:
    """The maps over ``grid`` x ``grid`` values of two joints (their limits, else +-pi)."""
    start = time.perf_counter()
    axes = map_axes(system, joints, grid, ranges)
    values = map_points(system, q0, p0, joints, grid_points(axes))
    return assemble_maps(joints, axes, values, time.perf_counter() - start)
