"""What ``planner simulate`` does with a saved plan: replay it again (a longer hold, the
independent checks), replay its torques open loop, or run the vibration-suppression law (32)
after its stop; each as a report (plain data, for ``simulation.json`` / ``control.json``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from planner.model.numeric import static_equilibrium
from planner.ocp.plan import Plan, verify
from planner.replay.simulate import torque_replay
from planner.theory.control import ControlRun, simulate_control


def replay_report(plan: Plan, path: Path, extra: float, torque_driven: bool = False) -> dict:
    """Replay ``plan`` (read from ``path``) with the arm held ``extra`` seconds after the stop;
    with ``torque_driven``, also its torques open loop through ``pin.aba``."""
    planned_status = plan.status
    verify(plan, extra=extra)
    replay = plan.replay
    consistent = not plan.failed_checks
    report = {"solution": str(path), "planned_status": planned_status,
              "replay_status": "consistent" if consistent else "contradicts the plan",
              "failed_checks": plan.failed_checks,
              "verification": {name: check.as_dict()
                               for name, check in plan.verification.items()},
              "metrics": plan.metrics, "extra_s": extra,
              "residual_vibration": {"energy_at_stop": replay.residual_energy,
                                     "amplitude_after_stop": replay.residual_amplitude,
                                     "p_equilibrium": replay.p_equilibrium,
                                     "hold": replay.hold}}
    if torque_driven:
        report["torque_driven"] = open_loop(plan)
    return report


def open_loop(plan: Plan) -> dict:
    """The planned torques (linear between collocation points) through ``pin.aba``, from the
    planned start: the full state at the knots and its largest deviations from the plan."""
    system, tr = plan.system, plan.trajectory
    m = system.m
    times = plan.transcription.point_times(plan.duration)
    order = np.argsort(times)
    result = torque_replay(system, times[order], plan.tau[order],
                           system.full_configuration(tr.pos[0, :m], tr.pos[0, m:]),
                           system.full_configuration(tr.vel[0, :m], tr.vel[0, m:]), tr.t)
    dq = float(np.abs(result["q"] - plan.knots("q")).max())
    dp = float(np.abs(result["p"] - plan.knots("p")).max()) if m else 0.0
    return {"active_deviation": dq, "passive_deviation": dp, **result}


def control_runs(plan: Plan, *, gain, xi: np.ndarray, duration: float, start: str = "stop",
                 velocity_gain: float = 50.0) -> dict[str, ControlRun]:
    """The law (32) with ``gain`` (and a null-space motion ``xi``) against the arm held still,
    for ``duration`` seconds from the plan's stop (its replayed end state) or from the case's
    start state (``start="start"``)."""
    system, problem = plan.system, plan.problem
    if start == "start":
        x0 = system.full_configuration(problem.p_start, problem.q_start)
        v0 = system.full_configuration(problem.pd_start, np.zeros(system.n))
        p_eq = static_equilibrium(system, problem.q_start) if problem.has_potential else None
    else:
        replay = verify(plan, extra=0.0).replay
        x0 = system.full_configuration(replay.p[-1], plan.knots("q")[-1])
        v0 = system.full_configuration(replay.pd[-1], np.zeros(system.n))
        p_eq = replay.p_equilibrium
    common = dict(p_eq=p_eq, torque_limit=problem.torque_limit, velocity_gain=velocity_gain)
    runs = {"held still": simulate_control(system, x0, v0, duration, hold=True, **common),
            "rns-damping": simulate_control(system, x0, v0, duration, gain=gain, **common)}
    if np.any(xi):
        runs["rns-damping + xi"] = simulate_control(system, x0, v0, duration, gain=gain, xi=xi,
                                                    **common)
    return runs


def control_report(path: Path, runs: dict[str, ControlRun], *, gain, xi, duration: float,
                   start: str) -> dict:
    """``control.json``: each run's decay rate, energies, torques and traces."""
    report = {"solution": str(path), "controller": "rns-damping", "from": start, "gain": gain,
              "xi": xi, "duration_s": duration, "runs": {}}
    for name, run in runs.items():
        report["runs"][name] = {"decay_rate_per_s": run.decay_rate(),
                                "energy_start": run.energy[0], "energy_end": run.energy[-1],
                                "peak_torque": run.peak_torque,
                                "torque_saturated_fraction": run.saturated,
                                "null_space_coupling_max": float(run.coupling_null.max()),
                                "t": run.t, "energy": run.energy, "p": run.p, "q": run.q}
    return report
