"""Files written by solve and simulate, and the command line around them."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from support import PROBLEMS

from planner.case import apply_overrides
from planner.cli import main
from planner.errors import InputError

FLEX = str(PROBLEMS / "flexible_base/flexible_2r.yaml")
KEYS = {"case", "status", "iterations", "build_time_s", "solve_time_s", "active_joints",
        "passive_coordinates", "transcription", "warm_start", "t", "q", "qd", "qdd", "p", "pd",
        "pdd", "tau", "midpoints", "metrics", "objective", "solver", "provenance"}
METRICS = {"replay_deviation", "base_attitude_change", "max_reaction_force",
           "residual_vibration_energy", "effort", "peak_torque", "goal_error"}


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    out = tmp_path_factory.mktemp("flex")
    code = main(["solve", FLEX, "--quiet", "--out", str(out), "--dt", "0.01"])
    return code, out


def test_solve_writes_the_contract_files(solved):
    code, out = solved
    assert code == 0
    data = json.loads((out / "solution.json").read_text())
    assert set(data) >= KEYS
    assert set(data["metrics"]) >= METRICS
    assert data["status"] == "optimal"
    assert data["active_joints"] == ["joint1", "joint2"]
    assert data["passive_coordinates"] == ["base_yaw"]
    assert data["warm_start"]["kind"] == "reactionless" and "iterations" in data
    N = data["transcription"]["intervals"]
    assert np.array(data["q"]).shape == (N + 1, 2) and np.array(data["tau"]).shape == (N + 1, 2)
    assert np.array(data["midpoints"]["q"]).shape == (N, 2)
    assert data["case"]["model"]["urdf_sha256"]
    assert data["provenance"]["case_sha256"] and data["provenance"]["casadi"]
    for png in ("coordinates", "torques", "reaction", "passive_energy", "replay"):
        assert (out / f"{png}.png").stat().st_size > 1000
    with (out / "trajectory.csv").open() as handle:
        rows = list(csv.reader(handle))
    assert rows[0][0] == "t [s]" and "q:joint1 [rad]" in rows[0] and "tau:joint2 [N m]" in rows[0]
    assert "pd:base_yaw [rad/s]" in rows[0]
    assert len(rows) == 1 + 201  # --dt 0.01 over 2 s


def test_simulate_replays_a_written_solution(solved, capsys):
    _, out = solved
    assert main(["simulate", str(out / "solution.json"), "--extra", "1", "--torque-driven",
                 "--no-plots"]) == 0
    text = capsys.readouterr().out
    assert "deviation" in text and "torque-driven" in text
    report = json.loads((out / "simulation.json").read_text())
    assert report["replay_status"] == "consistent"
    assert report["metrics"]["replay_deviation"] < 1e-4
    # the plan's own torques (linear between its collocation points), open loop through
    # pin.aba, stay close to the planned motion: measured 4.6e-4 rad (joints) and 3.95e-5 rad
    # (base; the plan's residual amplitude is 4.3e-5, its base deflection up to 1.0e-2)
    assert report["torque_driven"]["active_deviation"] < 1e-3
    assert report["torque_driven"]["passive_deviation"] < 1e-4
    assert report["residual_vibration"]["hold"]["t"][-1] == pytest.approx(3.0)


def test_simulate_refuses_a_changed_urdf(solved, tmp_path):
    _, out = solved
    data = json.loads((out / "solution.json").read_text())
    data["case"]["model"]["urdf_sha256"] = "0" * 64
    bad = out / "tampered.json"
    bad.write_text(json.dumps(data))
    assert main(["simulate", str(bad)]) == 2
    (tmp_path / "x.json").write_text("{not json")
    assert main(["simulate", str(tmp_path / "x.json")]) == 2


def test_set_overrides_and_bad_overrides(tmp_path, capsys):
    data = apply_overrides({"task": {"duration": 2.0}}, ["task.duration=3.5",
                                                         "objective.effort=1e-2",
                                                         "transcription.method=trapezoidal"],
                           "f.yaml")
    assert data["task"]["duration"] == 3.5 and data["objective"]["effort"] == 0.01
    assert data["transcription"]["method"] == "trapezoidal"
    with pytest.raises(InputError):
        apply_overrides({}, ["noequals"], "f.yaml")
    assert main(["solve", FLEX, "--set", "transcription.intervals=-3", "--out",
                 str(tmp_path)]) == 2
    assert "transcription.intervals" in capsys.readouterr().err
    assert main(["solve", FLEX, "--set", "objective.speed=1", "--out", str(tmp_path)]) == 2


def test_solve_rejects_an_analysis_only_case(tmp_path, capsys):
    assert main(["solve", str(PROBLEMS / "macro_mini/macro_mini.yaml"), "--out",
                 str(tmp_path)]) == 2
    assert "analysis only" in capsys.readouterr().err
