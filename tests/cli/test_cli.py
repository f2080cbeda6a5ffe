"""The command line: version, help, validate, analyze, exit codes, one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from support import PROBLEMS, ROOT

from planner import __version__
from planner.case import case_files
from planner.cli import main

PLANAR = str(PROBLEMS / "free_floating/planar_3r.yaml")


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "planner", *args], capture_output=True,
                          text=True, cwd=ROOT, timeout=120)


def test_version_and_help(capsys):
    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0
    assert __version__ in capsys.readouterr().out
    with pytest.raises(SystemExit) as info:
        main(["--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    for command in ("validate", "analyze", "bench"):
        assert command in out


def test_validate_all_problems(capsys):
    cases = [str(p) for p in case_files(PROBLEMS)]
    assert len(cases) >= 7
    assert main(["validate", *cases]) == 0
    assert capsys.readouterr().out.count(": ok") == len(cases)


def test_negative_vector_values_with_and_without_equals(capsys):
    assert main(["analyze", PLANAR, "--q", "-0.5,1,0.25", "--json"]) == 0
    first = json.loads(capsys.readouterr().out)
    assert main(["analyze", PLANAR, "--q=-0.5,1,0.25", "--json"]) == 0
    second = json.loads(capsys.readouterr().out)
    assert first["state"]["q"] == second["state"]["q"] == [-0.5, 1.0, 0.25]
    assert first["H_pq"] == second["H_pq"]
    assert main(["analyze", PLANAR, "--q", "joint2=-1", "--pd", "-0.1,0,0", "--json"]) == 0
    named = json.loads(capsys.readouterr().out)
    assert named["state"]["q"] == [0.0, -1.0, 0.0]
    assert named["state"]["pd"] == [-0.1, 0.0, 0.0]


def test_analyze_defaults_to_task_start(capsys):
    case = str(PROBLEMS / "free_floating/spatial_7dof.yaml")
    assert main(["analyze", case, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["state"]["q"] == [0.0, -0.3, 0.0, -2.0, 0.0,
                                                                  1.8, 0.8]


def test_bad_option_value_is_a_one_line_error(capsys):
    assert main(["analyze", PLANAR, "--q", "1,2"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "--q" in err and "expected 3 values" in err
    assert main(["analyze", PLANAR, "--qd", "joint9=1"]) == 2
    assert "joint9" in capsys.readouterr().err


def test_bad_case_exits_2_without_traceback(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("model:\n  urdf: nowhere.urdf\n")
    result = run("validate", str(bad))
    assert result.returncode == 2
    assert result.stderr.strip().count("\n") == 0
    assert "Traceback" not in result.stderr
    assert str(bad) in result.stderr and "model.urdf" in result.stderr
    missing = run("analyze", str(tmp_path / "absent.yaml"))
    assert missing.returncode == 2 and "case file not found" in missing.stderr


def test_text_report_runs_as_a_command():
    result = run("analyze", PLANAR, "--q=0.3,-0.2,0.1")
    assert result.returncode == 0, result.stderr
    assert "generalized Jacobian" in result.stdout
