"""The command line: version, help, validate, analyze, exit codes, one-line errors."""

from __future__ import annotations

import json
import os
import re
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


def test_validate_reports_every_bad_file(tmp_path, capsys):
    """One line per bad file, every file checked, exit 2 if any is bad."""
    negative = tmp_path / "negative.yaml"
    negative.write_text((PROBLEMS / "flexible_base/flexible_2r.yaml").read_text()
                        .replace("duration:", "duration: -1.0\n  old_duration:"))
    missing = tmp_path / "missing.yaml"
    assert main(["validate", str(missing), PLANAR, str(negative)]) == 2
    captured = capsys.readouterr()
    assert f"{PLANAR}: ok" in captured.out
    errors = captured.err.strip().splitlines()
    assert len(errors) == 2 and str(missing) in errors[0] and str(negative) in errors[1]


def test_an_output_folder_that_cannot_be_is_bad_input_before_the_work(tmp_path, capsys):
    """--out naming a file, a place under one or a dangling link is exit 2 naming --out, and
    nothing is built or solved first (the phase log holds no activity but the command's)."""
    a_file = tmp_path / "a_file"
    a_file.write_text("")
    dangling = tmp_path / "dangling"
    dangling.symlink_to(tmp_path / "nothing")
    flexible = str(PROBLEMS / "flexible_base/flexible_2r.yaml")
    for out, words in ((a_file, "is a file, not a folder"), (a_file / "sub", "is a file"),
                       (dangling, "is a link to nothing")):
        log = tmp_path / "phases.txt"
        log.unlink(missing_ok=True)
        result = subprocess.run([sys.executable, "-m", "planner", "solve", flexible, "--quiet",
                                 "--no-plots", "--out", str(out)], capture_output=True,
                                text=True, cwd=ROOT, timeout=120,
                                env={**os.environ, "PLANNER_PHASE_LOG": str(log)})
        assert result.returncode == 2, result.stderr
        assert "--out" in result.stderr and words in result.stderr
        assert result.stderr.strip().count("\n") == 0
        assert log.read_text().split() == ["running", "solve"], log.read_text()
    assert main(["map", PLANAR, "--joints", "joint1", "joint2", "--grid", "2",
                 "--out", str(a_file)]) == 2
    assert "--out" in capsys.readouterr().err
    assert not list(tmp_path.glob("**/tmp*")), "a probe folder was left behind"


def test_a_name_that_is_a_path_is_refused_for_the_default_folder(tmp_path, capsys):
    """``name`` makes the default folder results/<name>/: a path there (out of results/) is
    exit 2 naming the field; with --out the name is only a label."""
    flexible = str(PROBLEMS / "flexible_base/flexible_2r.yaml")
    for name in ("../../elsewhere", "a/b", ".."):
        assert main(["solve", flexible, "--quiet", "--no-plots", "--set", f"name={name}"]) == 2
        err = capsys.readouterr().err
        assert "name:" in err and "cannot name the output folder" in err
    assert main(["solve", flexible, "--quiet", "--no-plots", "--set", "name=a/b",
                 "--out", str(tmp_path / "out")]) == 0
    assert (tmp_path / "out" / "solution.json").is_file()


def test_a_reader_that_goes_away_ends_the_command_quietly():
    """stdout a pipe whose reader has closed it (``planner robots | head -1``): exit 141 as
    SIGPIPE would, no traceback; with Python's own buffering (the output smaller than its
    buffer, flushed at the end), not only unbuffered."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    for args in (["analyze", PLANAR, "--json"], ["robots"]):
        read, write = os.pipe()
        os.close(read)
        try:
            result = subprocess.run([sys.executable, "-m", "planner", *args], stdout=write,
                                    stderr=subprocess.PIPE, text=True, cwd=ROOT, timeout=120,
                                    env=env)
        finally:
            os.close(write)
        assert result.returncode == 141 and result.stderr == "", (args, result.stderr)


def test_no_negative_zero_in_the_text_report():
    result = run("analyze", PLANAR)
    assert result.returncode == 0, result.stderr
    assert not re.search(r"(?<![\w.])-0(?![\w.])", result.stdout), result.stdout
