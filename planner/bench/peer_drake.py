"""Peer solver for the benchmark: Drake's ``DirectCollocation`` + IPOPT on a reference problem.

``solve(spec)`` builds a continuous-time ``MultibodyPlant`` from the spec's URDF, adds the base
joint(s) above the root link (a ``PlanarJoint`` for a planar free base, a ``RevoluteJoint``
about world z, optionally with a ``RevoluteSpring`` and joint damping, for a one-rotation
base), actuates only the active joints, transcribes the rest-to-rest problem with Drake's
``DirectCollocation`` on a fixed uniform grid and solves it with Drake's ``IpoptSolver``
(Drake's default IPOPT options, limited-memory Hessian, ``max_iter`` 1000).

Run as ``python -m planner.bench.peer_drake spec.json [repeats]``: prints the result as one
JSON line on stdout (IPOPT's console output is silenced and any native output is sent to
stderr).
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

PEER = "drake-dircol-ipopt"
MAX_ITER = 1000
_PLANAR_DOFS = ("x", "y", "yaw")


def _drake_version() -> str | None:
    """The installed Drake version string, if it can be found."""
    try:
        from importlib.metadata import version

        return version("drake")
    except Exception:  # a version string is a courtesy, never fatal
        return getattr(__import__("pydrake"), "__version__", None)


def _build_plant(spec: dict):
    """The finalized plant and, per spec coordinate, its index in Drake's state vector."""
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    plant = MultibodyPlant(time_step=0.0)
    (model,) = Parser(plant).AddModels(spec["urdf"])
    root = plant.GetBodyByName(spec["root_link"], model)
    base = spec["base"]
    dofs = list(base["dofs"])
    passive = list(spec["passive"])
    m = len(dofs)
    if len(passive) != m:
        raise ValueError(f"{len(passive)} passive names for {m} base dofs")
    K = np.asarray(base.get("stiffness", np.zeros((m, m))), dtype=float).reshape(m, m)
    D = np.asarray(base.get("damping", np.zeros((m, m))), dtype=float).reshape(m, m)
    for name, mat in (("stiffness", K), ("damping", D)):
        if np.any(mat != np.diag(np.diag(mat))):
            raise NotImplementedError(f"non-diagonal base {name}: no Drake joint element for it")

    joint, base_index = _add_base_joint(plant, root, dofs, K, D)

    active = [plant.GetJointByName(name, model) for name in spec["active"]]
    actuators = []
    for j in active:
        if j.num_velocities() != 1:
            raise ValueError(f"active joint {j.name()} is not a 1-DOF joint")
        # No effort limit in the plant: the torque bounds are NLP bounds.
        actuators.append(plant.AddJointActuator(f"{j.name()}_actuator", j))
    plant.mutable_gravity_field().set_gravity_vector(np.asarray(spec["gravity"], dtype=float))
    plant.Finalize()

    nq = plant.num_positions()
    if nq != plant.num_velocities() or nq != m + len(active):
        raise RuntimeError(f"plant has {nq} positions, {plant.num_velocities()} velocities; "
                           f"expected {m + len(active)} (did Drake add a floating joint?)")
    idx = {
        "q": [j.position_start() for j in active],
        "qd": [nq + j.velocity_start() for j in active],
        "p": [joint.position_start() + base_index[d] for d in dofs],
        "pd": [nq + joint.velocity_start() + base_index[d] for d in dofs],
        "u": [a.input_start() for a in actuators],
    }
    return plant, idx, K


def _add_base_joint(plant, root, dofs: list[str], K: np.ndarray, D: np.ndarray):
    """The base's joint (and spring) from the world to the root link: (joint, index of each
    base dof in the joint's coordinates)."""
    from pydrake.multibody.tree import PlanarJoint, RevoluteJoint, RevoluteSpring

    # The joint connects the world frame to the root link's own frame (its URDF link frame).
    world, child = plant.world_frame(), root.body_frame()
    if dofs == ["yaw"]:
        joint = plant.AddJoint(RevoluteJoint("base_yaw_joint", world, child, [0.0, 0.0, 1.0],
                                             damping=float(D[0, 0])))
        if K[0, 0] != 0.0:
            plant.AddForceElement(RevoluteSpring(joint, 0.0, float(K[0, 0])))
        base_index = {dofs[0]: 0}
    elif sorted(dofs) == sorted(_PLANAR_DOFS):
        if np.any(K != 0.0):
            raise NotImplementedError("a spring on a planar base: no Drake force element for it")
        order = [dofs.index(d) for d in _PLANAR_DOFS]
        joint = plant.AddJoint(PlanarJoint("base_planar_joint", world, child,
                                           damping=np.diag(D)[order]))
        base_index = {d: i for i, d in enumerate(_PLANAR_DOFS)}  # PlanarJoint: (x, y, theta)
    else:
        raise NotImplementedError(f"base dofs {dofs}: only ['yaw'] or planar (x, y, yaw)")
    return joint, base_index


def _build_program(spec: dict):
    """Plant + DirectCollocation program with constraints, costs; returns what solving needs."""
    from pydrake.planning import DirectCollocation

    plant, idx, K = _build_plant(spec)
    context = plant.CreateDefaultContext()
    N = int(spec["intervals"])
    T = float(spec["duration"])
    h = T / N
    dircol = DirectCollocation(plant, context, num_time_samples=N + 1, minimum_time_step=h,
                               maximum_time_step=h,
                               input_port_index=plant.get_actuation_input_port().get_index())
    prog = dircol.prog()
    nx = plant.num_multibody_states()
    nu = plant.num_actuated_dofs()

    x0 = np.zeros(nx)
    x0[idx["q"]] = spec["q_start"]
    x0[idx["p"]] = spec["p_start"]
    prog.AddBoundingBoxConstraint(x0, x0, dircol.initial_state())
    xf = dircol.final_state()
    goal = np.concatenate([np.asarray(spec["q_goal"], dtype=float), np.zeros(len(idx["qd"]))])
    prog.AddBoundingBoxConstraint(goal, goal, xf[idx["q"] + idx["qd"]])
    lim = np.zeros(nu)
    lim[idx["u"]] = np.asarray(spec["torque_limit"], dtype=float)
    for k in range(N + 1):
        prog.AddBoundingBoxConstraint(-lim, lim, dircol.input(k))

    x, u = dircol.state(), dircol.input()
    objective = dict(spec["objective"])
    running = 0.0
    effort = float(objective.pop("effort", 0.0))
    if effort:
        running = running + effort * u.dot(u)
    passive = list(spec["passive"])
    for name, weight in objective.pop("base_motion", {}).items():
        rate = x[idx["pd"][passive.index(name)]]
        running = running + float(weight) * rate * rate
    if not isinstance(running, float):
        dircol.AddRunningCost(running)
    Hp = None
    w_res = float(objective.pop("residual_vibration", 0.0))
    if w_res:
        # Base energy at T with the arm locked at the goal: H_p from the mass matrix at q_goal
        # (base at p_start), a constant: the closest equivalent of a configuration-dependent H_p.
        ctx = plant.CreateDefaultContext()
        xg = x0.copy()
        xg[idx["q"]] = spec["q_goal"]
        plant.SetPositionsAndVelocities(ctx, xg)
        M = plant.CalcMassMatrix(ctx)
        v = [i - plant.num_positions() for i in idx["pd"]]
        Hp = M[np.ix_(v, v)]
        p, pd = xf[idx["p"]], xf[idx["pd"]]
        dircol.AddFinalCost(w_res * (0.5 * pd.dot(Hp @ pd) + 0.5 * p.dot(K @ p)))
    if objective:
        raise NotImplementedError(f"objective terms {sorted(objective)} not supported")
    return plant, dircol, prog, idx, x0, Hp


def _initial_guess(spec: dict, dircol, idx: dict, x0: np.ndarray, nu: int) -> None:
    """Straight line in the active coordinates, with its (constant) rates, as the planner's
    ``linear`` warm start; passive coordinates held at their start, zero passive rates; zero
    inputs."""
    from pydrake.trajectories import PiecewisePolynomial

    T = float(spec["duration"])
    q0, qT = np.asarray(spec["q_start"], dtype=float), np.asarray(spec["q_goal"], dtype=float)
    xs, xT = x0.copy(), x0.copy()
    xT[idx["q"]] = qT
    xs[idx["qd"]] = xT[idx["qd"]] = (qT - q0) / T
    breaks = [0.0, T]
    x_traj = PiecewisePolynomial.FirstOrderHold(breaks, np.column_stack([xs, xT]))
    u_traj = PiecewisePolynomial.FirstOrderHold(breaks, np.zeros((nu, 2)))
    dircol.SetInitialTrajectory(u_traj, x_traj)


def _ipopt_iterations(log: Path) -> int | None:
    """The iteration count from an IPOPT log file, or ``None``."""
    try:
        text = log.read_text(errors="replace")
    except OSError:
        return None
    found = re.findall(r"Number of Iterations\.*:\s*(\d+)", text)
    if found:
        return int(found[-1])
    rows = re.findall(r"^\s*(\d+)r?\s+[-+]?\d", text, flags=re.MULTILINE)
    return int(rows[-1]) if rows else None


def _max_violation(prog, result) -> float:
    """The largest bound violation over all of the program's constraints at the result."""
    z = result.GetSolution()
    worst = 0.0
    for binding in prog.GetAllConstraints():
        value = prog.EvalBinding(binding, z)
        c = binding.evaluator()
        gap = np.maximum(c.lower_bound() - value, value - c.upper_bound())
        if gap.size:
            worst = max(worst, float(np.max(gap)))
    return worst


def _timed_solves(spec, plant, dircol, prog, idx, x0, solver, repeats):
    """``repeats`` solves from the same fresh guess: the first result, the times, and the
    iterations (parsed from IPOPT's log file)."""
    sid = solver.solver_id()
    solve_s: list[float] = []
    iterations: list[int | None] = []
    first = None
    with tempfile.TemporaryDirectory(prefix="peer_drake_") as tmp:
        for r in range(max(1, int(repeats))):
            log = Path(tmp) / f"ipopt_{r}.log"
            prog.SetSolverOption(sid, "output_file", str(log))
            _initial_guess(spec, dircol, idx, x0, plant.num_actuated_dofs())
            t0 = time.perf_counter()
            result = solver.Solve(prog)
            solve_s.append(time.perf_counter() - t0)
            iterations.append(_ipopt_iterations(log))
            if first is None:
                first = result
    return first, solve_s, iterations


def _notes(prog, result, idx, Hp, solve_s, iterations) -> list[str]:
    """What the Drake peer does, for the report."""
    notes = [
        "Drake DirectCollocation: cubic Hermite states, first-order-hold inputs, dynamics "
        "collocated at interval midpoints (Hermite-Simpson); running cost by Drake's trapezoid "
        "rule over the knots; fixed uniform steps T/N (min = max time step).",
        "Torque bounds as variable bounds at every knot (so also between knots, under the "
        "first-order hold); actuators have no effort limit in the plant.",
        "Initial guess: active coordinates linear in time from start to goal with the rates "
        "of that line (not zero), passive at start with zero rates, zero inputs; the same fresh "
        "guess for every repeat.",
        "Drake's default IPOPT options (limited-memory Hessian), max_iter 1000; console "
        "print_level 0 and sb=yes, iterations parsed from IPOPT's output_file log.",
        f"Reported trajectories, status, objective and iterations are from solve 1 of "
        f"{len(solve_s)}; iterations per solve: {iterations}.",
        f"Largest constraint violation at the returned point (collocation defects, boundary "
        f"and torque bounds): {_max_violation(prog, result):.3g}.",
    ]
    if len(idx["p"]) == 3:
        notes.append("Planar base: Drake PlanarJoint, rates (xdot, ydot, yawdot) of the world "
                     "x, y and yaw of the root link frame.")
    if Hp is not None:
        notes.append(
            "Residual vibration as a terminal cost 0.5 pd'H_p pd + 0.5 p'K p with H_p a constant "
            f"= {np.round(Hp, 6).tolist()} (base block of the mass matrix at q_goal, base at "
            "p_start; closest equivalent of the planner's H_p(q_goal)); damping not in it.")
    return notes


def solve(spec: dict, repeats: int = 5) -> dict:
    """Solve ``spec`` with Drake DirectCollocation + IPOPT ``repeats`` times; see module doc."""
    import pydrake.planning  # noqa: F401 - import before timing the build
    from pydrake.solvers import IpoptSolver

    start = time.perf_counter()
    plant, dircol, prog, idx, x0, Hp = _build_program(spec)
    build_s = time.perf_counter() - start

    solver = IpoptSolver()
    if not solver.available():
        raise RuntimeError("Drake's IpoptSolver is not available")
    sid = solver.solver_id()
    prog.SetSolverOption(sid, "max_iter", MAX_ITER)
    prog.SetSolverOption(sid, "print_level", 0)  # console: silent
    prog.SetSolverOption(sid, "sb", "yes")  # no IPOPT banner on the console
    prog.SetSolverOption(sid, "file_print_level", 5)

    result, solve_s, iterations = _timed_solves(spec, plant, dircol, prog, idx, x0, solver,
                                                repeats)
    details = result.get_solver_details()
    ipopt_status = details.ConvertStatusToString()
    t = dircol.GetSampleTimes(result)
    X = dircol.GetStateSamples(result)
    U = dircol.GetInputSamples(result)

    def rows(index: list[int], A: np.ndarray) -> list[list[float]]:
        return A[index, :].T.tolist()

    notes = _notes(prog, result, idx, Hp, solve_s, iterations)
    return {
        "peer": PEER,
        "version": _drake_version(),
        "status": ipopt_status,
        "success": bool(result.is_success()),
        "iterations": iterations[0],
        "objective": float(result.get_optimal_cost()),
        "build_s": build_s,
        "solve_s": solve_s,
        "t": [float(v) for v in t],
        "q": rows(idx["q"], X),
        "qd": rows(idx["qd"], X),
        "p": rows(idx["p"], X),
        "pd": rows(idx["pd"], X),
        "tau": rows(idx["u"], U),
        "motion": "cubic hermite",  # DirectCollocation's state trajectory between its knots
        "notes": " ".join(notes) + f" Drake result: {result.get_solution_result().name}.",
    }


@contextlib.contextmanager
def _stdout_to_stderr():
    """Send everything written to file descriptor 1 (native code included) to stderr."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        os.dup2(2, 1)
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


def main(argv: list[str]) -> None:
    """``peer_drake spec.json [repeats]``: one JSON line on stdout."""
    spec = json.loads(Path(argv[1]).read_text())
    repeats = int(argv[2]) if len(argv) > 2 else 1
    with _stdout_to_stderr():
        out = solve(spec, repeats=repeats)
    print(json.dumps(out))


if __name__ == "__main__":
    main(sys.argv)
