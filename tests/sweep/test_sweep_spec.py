"""The sweep file and ``--set``'s list indexing, without a cluster: the cases a sweep stands
for, their structure keys, and the bad files that stop it before any work (one line, exit 2)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import yaml
from support import PROBLEMS

from planner.case import apply_overrides, load_case
from planner.cli import main
from planner.errors import InputError
from planner.model.urdf import coordinate_names
from planner.sweep.engine import chunks
from planner.sweep.spec import load_sweep, structure_key
from planner.sweep.worker import Job

P2 = PROBLEMS / "benchmarks/p2_flexible_2r.yaml"
BOOM = PROBLEMS / "flexible_base/long_reach_6r.yaml"


def _sweep_file(tmp_path, vary, **extra) -> str:
    path = tmp_path / "sweeps" / "s.yaml"
    path.parent.mkdir(exist_ok=True)
    path.write_text(yaml.safe_dump({"case": f"{P2}", "vary": vary, **extra}))
    return str(path)


# -- --set: lists by position and by coordinate name ----------------------------------------------

def test_set_indexes_a_list_by_position_or_by_coordinate_name():
    case = load_case(P2, ["task.goal.0=1.3", "task.goal.joint2=-0.5"], coordinate_names)
    assert case.task.goal == [1.3, -0.5]
    boom = load_case(BOOM, ["model.base.stiffness.1=5000", "model.base.stiffness.yaw=650"])
    # stored in coordinate order as a matrix; the file lists x, y, z, yaw, pitch, roll
    np.testing.assert_array_equal(np.diag(boom.model.base.stiffness),
                                  [6.0e3, 5.0e3, 8.0e3, 650.0, 600.0, 400.0])
    limits = load_case(P2, ["limits.torque=[5, 5]", "limits.torque.joint1=4"], coordinate_names)
    assert limits.limits.torque == [4.0, 5.0]


@pytest.mark.parametrize(("assignment", "names", "message"), [
    ("task.goal.2=1", True, "position 2 is out of range: task.goal has 2 entries (0..1)"),
    ("task.goal.joint9=1", True, "'joint9' is not a coordinate of task.goal (known: joint1, "
                                 "joint2)"),
    ("task.goal.joint1=1", False, "'joint1' is not a position in task.goal (0..1); coordinate "
                                  "names need the system"),
    ("task.duration.0=1", True, "'task.duration' is a single value (2.0) in this case, not a "
                                "section or a list: set it whole (--set task.duration=...)"),
    ("model.base.stiffness.0=1", True, "'model.base.stiffness' is a single value (200.0) in "
                                       "this case, not a section or a list: set it whole (--set "
                                       "model.base.stiffness=...)"),
])
def test_a_bad_list_index_names_the_override(assignment, names, message):
    with pytest.raises(InputError) as error:
        load_case(P2, [assignment], coordinate_names if names else None)
    assert str(error.value) == f"{P2}: --set {assignment.split('=')[0]}: {message}"


def test_set_still_creates_sections_and_refuses_values_as_sections():
    data = apply_overrides({"task": {"duration": 2.0}}, ["solver.ipopt.max_iter=5"], "f.yaml")
    assert data["solver"] == {"ipopt": {"max_iter": 5}}


# -- the cases -----------------------------------------------------------------------------------

def test_grid_is_the_product_in_the_order_of_vary(tmp_path):
    sweep = load_sweep(_sweep_file(tmp_path, {"task.duration": {"linspace": [1.0, 2.0, 3]},
                                              "task.goal.0": [0.5, 1.0]}))
    expected = [{"task.duration": d, "task.goal.0": g}
                for d, g in itertools.product(np.linspace(1.0, 2.0, 3), [0.5, 1.0])]
    assert sweep.cases == expected  # the last key fastest
    assert len(set(sweep.structures)) == 1  # duration and goal are parameters of one NLP
    assert sweep.case_data(3)["task"]["goal"] == [1.0, -1.0471975511965976]


def test_random_mode_is_seeded_and_stays_in_the_ranges(tmp_path):
    vary = {"task.duration": {"linspace": [1.0, 2.0, 2]},
            "model.base.stiffness": {"geomspace": [100.0, 400.0, 2]},
            "objective.effort": [1e-3, 1e-2]}
    first = load_sweep(_sweep_file(tmp_path, vary, mode={"random": 40, "seed": 7}))
    again = load_sweep(_sweep_file(tmp_path, vary, mode={"random": 40, "seed": 7}))
    other = load_sweep(_sweep_file(tmp_path, vary, mode={"random": 40, "seed": 8}))
    assert first.cases == again.cases != other.cases
    durations = [c["task.duration"] for c in first.cases]
    stiffness = [c["model.base.stiffness"] for c in first.cases]
    assert 1.0 <= min(durations) < max(durations) <= 2.0
    assert 100.0 <= min(stiffness) < max(stiffness) <= 400.0
    assert {c["objective.effort"] for c in first.cases} == {1e-3, 1e-2}
    # the stiffness is the model: one structure per value; the weight is a parameter
    assert len(set(first.structures)) == len(set(stiffness))


def test_structure_keys_follow_what_the_nlp_is_built_for():
    base = load_case(P2)
    same = [["task.duration=1.2"], ["task.goal=[1.0, -0.5]"], ["objective.effort=0.1"],
            ["task.start=[0.1, 0.0]"]]
    other = [["model.base.stiffness=150"], ["transcription.intervals=60"],
             ["objective.base_reaction=1.0"], ["task.duration={min: 1, max: 3}"],
             ["limits.torque=4.0"]]
    key = structure_key(base)
    assert all(structure_key(load_case(P2, change)) == key for change in same)
    assert all(structure_key(load_case(P2, change)) != key for change in other)


def test_chunks_are_contiguous_and_cover_the_cases_once():
    jobs = [Job(i, {}, "") for i in range(11)]
    parts = chunks(jobs, 3)
    assert [[j.case_id for j in part] for part in parts] == [[0, 1, 2, 3], [4, 5, 6, 7],
                                                             [8, 9, 10]]
    assert [len(part) for part in chunks(jobs[:2], 4)] == [1, 1]


# -- bad sweep files: one line, exit 2, before any work --------------------------------------------

@pytest.mark.parametrize(("vary", "field", "message"), [
    ({"task.duraton": [1.0, 2.0]}, "vary.task.duraton",
     "unknown key (case 0: task.duraton = 1.0)"),
    ({"task.duration": [2.0, -1.0]}, "vary.task.duration",
     "must be positive (case 1: task.duration = -1.0)"),
    ({"task.goal.joint7": [1.0]}, "vary.task.goal.joint7",
     "'joint7' is not a coordinate of task.goal (known: joint1, joint2)"),
    ({"task.duration": []}, "vary.task.duration", "is empty: no value to vary over"),
    ({"task.duration": {"linspace": [1.0, 2.0, 0]}}, "vary.task.duration",
     "linspace: count 0 is an empty range (at least 1)"),
    ({"task.duration": 2.0}, "vary.task.duration",
     "must be a list of values or {linspace: [start, stop, count]} (or geomspace)"),
    ({}, "vary", "needs at least one key path to vary"),
])
def test_bad_sweep_file_is_one_line_exit_2_before_any_work(tmp_path, capsys, vary, field,
                                                           message):
    path = _sweep_file(tmp_path, vary)
    out = tmp_path / "out"
    assert main(["sweep", path, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err == f"planner: error: {path}: {field}: {message}\n"
    assert not out.exists()  # no folder, no cluster: nothing started


def test_bad_sweep_keys_and_options(tmp_path, capsys):
    path = _sweep_file(tmp_path, {"task.duration": [1.0]}, warm_start="previous")
    assert main(["sweep", path]) == 2
    assert "warm_start: Input should be 'case' or 'neighbour'" in capsys.readouterr().err
    path = _sweep_file(tmp_path, {"task.duration": [1.0]})
    assert main(["sweep", path, "--workers", "0"]) == 2
    assert capsys.readouterr().err == "planner: error: --workers: must be at least 1\n"
    missing = tmp_path / "sweeps" / "m.yaml"
    missing.write_text("case: nowhere.yaml\nvary: {task.duration: [1.0]}\n")
    assert main(["sweep", str(missing)]) == 2
    assert capsys.readouterr().err.startswith(f"planner: error: {missing.parent}/nowhere.yaml: "
                                              "case file not found")


def test_bench_sweep_accounts_for_the_workers_time(capsys):
    from planner.bench.sweep import family, spans

    # worker 7: two tasks 0.5 s apart, each 0.1 s longer than its case's solve
    measured = spans([(1.0, 7, 10.0, 11.1), (2.0, 7, 11.6, 13.7), (1.0, 8, 10.0, 11.0)], 3)
    assert measured["gap_per_case_s"] == pytest.approx(0.5 / 3)
    assert measured["in_task_per_case_s"] == pytest.approx(0.2 / 3)
    assert len(family(1000).cases) == 1000 and len(family(40).cases) == 40
    assert main(["bench", "sweep", "--cases", "3"]) == 2
    assert capsys.readouterr().err == "planner: error: --cases: must be at least 4\n"


def test_a_sweep_of_a_robot_by_name(tmp_path):
    """``model.robot`` cases sweep like any other: from a file and from a Case; the manifest's
    URDF sha256 is the robot's URDF's."""
    import hashlib

    from planner.model.robots import installed_package, resolve_robot
    from planner.sweep.engine import urdf_sha256
    from planner.sweep.spec import sweep_from_python

    if installed_package() is None:
        pytest.skip("example-robot-data is not installed")  # make test installs it
    case_path = PROBLEMS / "real/kinova_free_floating.yaml"
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump({"case": str(case_path),
                                    "vary": {"task.duration": [5.0, 6.0]}}))
    from_file = load_sweep(path)
    from_case = sweep_from_python(load_case(case_path), {"task.duration": [5.0, 6.0]})
    assert len(from_file.cases) == len(from_case.cases) == 2
    expected = hashlib.sha256(resolve_robot("kinova").urdf.read_bytes()).hexdigest()
    assert urdf_sha256(from_file) == urdf_sha256(from_case) == expected


def test_rows_of_tasks_the_cluster_lost_are_run_again_on_resume(tmp_path):
    import json

    from planner.sweep.table import CLUSTER_FAILURE, lost, read_rows

    rows = [{"case_id": 0, "status": "optimal"},
            {"case_id": 1, "status": "error", "error": f"{CLUSTER_FAILURE}: KilledWorker: x"},
            {"case_id": 0, "status": "error", "error": "a later duplicate"},
            {"case_id": 1, "status": "optimal"}]
    path = tmp_path / "rows.jsonl"
    path.write_text("".join(json.dumps(row) + "\n" for row in rows))
    read = {row["case_id"]: row for row in read_rows(path)}
    assert read[0]["status"] == "optimal"  # the first finished row stays
    assert read[1]["status"] == "optimal"  # a lost task's row gives way to its re-run
    assert lost(rows[1]) and not lost(rows[0]) and not lost(rows[2])
