"""SIGINT and SIGTERM in real ``python -m planner`` processes, during the build, the C compile,
IPOPT and the writing of files: exit 130 / 143 within 1 s of the signal, exactly one line on
stderr naming what was interrupted, no traceback, and no partial output, cache entry, temporary
or compiler process left behind.

The process says where it is through ``PLANNER_PHASE_LOG`` (a line per activity it enters), and
``PLANNER_PAUSE_BEFORE_RENAME`` holds the rename of one named output, so that the signal lands
between a complete temporary write and its rename, every time.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest
from support import PROBLEMS, ROOT

SPATIAL = PROBLEMS / "free_floating/spatial_7dof.yaml"
FLEXIBLE_ARM = PROBLEMS / "flexible_arm/flexible_arm_2link.yaml"
FLEXIBLE_2R = PROBLEMS / "flexible_base/flexible_2r.yaml"
EXIT = {signal.SIGINT: 130, signal.SIGTERM: 143}
LATENCY_S = 1.0


@dataclass
class Outcome:
    returncode: int
    stderr: str
    latency_s: float  # from the signal to the process's exit
    phases: list[str]


def interrupt(args: list[str], tmp_path: Path, *, at: str, signum: int, delay: float = 0.0,
              env: dict | None = None) -> Outcome:
    """Run ``planner ARGS``, send ``signum`` ``delay`` s after the phase log shows ``at``."""
    log = tmp_path / "phases.log"
    (tmp_path / "tmp").mkdir(exist_ok=True)
    environment = {**os.environ, "PLANNER_PHASE_LOG": str(log),
                   "PLANNER_CACHE": str(tmp_path / "cache"), "TMPDIR": str(tmp_path / "tmp"),
                   **(env or {})}
    process = subprocess.Popen([sys.executable, "-m", "planner", *args], cwd=ROOT,
                               env=environment, stdout=subprocess.DEVNULL,
                               stderr=subprocess.PIPE, text=True, preexec_fn=_default_sigint)
    try:
        deadline = time.monotonic() + 25
        while not any(line.startswith(at) for line in _lines(log)):
            assert process.poll() is None, f"ended before '{at}': {process.stderr.read()}"
            assert time.monotonic() < deadline, f"never reached '{at}': {_lines(log)}"
            time.sleep(0.005)
        time.sleep(delay)
        sent = time.monotonic()
        process.send_signal(signum)
        _, stderr = process.communicate(timeout=10)
        latency = time.monotonic() - sent
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    return Outcome(process.returncode, stderr, latency, _lines(log))


def _default_sigint() -> None:
    """The child as a terminal would start it: a test run in the background (``nohup``, ``&``
    in a script) has SIGINT ignored, and planner keeps a signal ignored that it found so."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _lines(path: Path) -> list[str]:
    return path.read_text().splitlines() if path.exists() else []


def assert_interrupted(outcome: Outcome, signum: int, during: str) -> None:
    name = signal.Signals(signum).name
    assert outcome.returncode == EXIT[signum], outcome
    assert "Traceback" not in outcome.stderr
    assert outcome.stderr.splitlines() == [f"planner: interrupted by {name} while {during}"], \
        outcome
    assert outcome.latency_s < LATENCY_S, outcome


def temporaries(folder: Path) -> list[Path]:
    """Everything the atomic writes leave only while they run: ``.NAME.XXXXXXXX.tmp``."""
    return [p for p in folder.rglob("*") if p.name.endswith(".tmp")]


def eventually(condition, timeout: float = 3.0) -> bool:
    """A condition other processes (a terminated compiler) make true soon."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.05)
    return True


def processes_mentioning(text: str) -> list[str]:
    found = []
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            args = cmdline.read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if text in args:
            found.append(args)
    return found


def test_while_building(tmp_path):
    """The symbolic functions of the spatial model take seconds to build."""
    out = tmp_path / "out"
    outcome = interrupt(["solve", str(SPATIAL), "--set", "solver.compile=false", "--out",
                         str(out)], tmp_path, at="transcribing the NLP", delay=0.3,
                        signum=signal.SIGINT)
    assert_interrupted(outcome, signal.SIGINT, "transcribing the NLP")
    assert not out.exists()
    assert not temporaries(tmp_path)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_while_compiling(tmp_path, signum):
    """An empty cache: the spatial model's derivatives are compiled (seconds of cc). No library
    is cached, the scratch folder is gone and so are the compilers and their temporary files."""
    cache = tmp_path / "cache"
    outcome = interrupt(["solve", str(SPATIAL), "--quiet", "--set", "solver.compile=true",
                         "--out", str(tmp_path / "out")],
                        tmp_path, at="compiling C code", delay=0.5, signum=signum)
    assert_interrupted(outcome, signum, "compiling C code")
    entries = list(cache.rglob("*"))
    assert [p.name for p in entries] == [f"casadi-{_casadi_version()}"], entries
    assert eventually(lambda: not processes_mentioning(str(cache))), \
        processes_mentioning(str(cache))
    assert eventually(lambda: not list((tmp_path / "tmp").iterdir())), \
        list((tmp_path / "tmp").iterdir())
    assert not (tmp_path / "out").exists()


def _casadi_version() -> str:
    import casadi

    return casadi.__version__


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_inside_ipopt(tmp_path, signum):
    """400 intervals: IPOPT runs for about 2 s, in one call that holds the worker thread."""
    out = tmp_path / "out"
    outcome = interrupt(["solve", str(FLEXIBLE_ARM), "--set", "transcription.intervals=400",
                         "--out", str(out)], tmp_path, at="solving with IPOPT", delay=0.3,
                        signum=signum)
    assert_interrupted(outcome, signum, "solving with IPOPT")
    assert not out.exists()
    assert not temporaries(tmp_path)


@pytest.mark.parametrize("held", ["solution.json", "new"])
def test_writing_a_new_folder(tmp_path, held):
    """Held before the rename of its first file, or of the complete folder itself: the folder
    never appears, and nothing of it is left."""
    out = tmp_path / "new"
    outcome = interrupt(["solve", str(FLEXIBLE_2R), "--quiet", "--out", str(out)], tmp_path,
                        at=f"paused before renaming {held}", signum=signal.SIGINT,
                        env={"PLANNER_PAUSE_BEFORE_RENAME": held})
    assert_interrupted(outcome, signal.SIGINT, f"writing {held}" + ("/" if held == "new" else ""))
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cache", "phases.log", "tmp"]


def test_writing_an_existing_folder(tmp_path):
    """Held before trajectory.csv replaces the old one: solution.json is new and complete, the
    old trajectory.csv and figures are untouched, no temporary is left."""
    out = tmp_path / "old"
    out.mkdir()
    for name in ("solution.json", "trajectory.csv", "coordinates.png"):
        (out / name).write_text("old\n")
    outcome = interrupt(["solve", str(FLEXIBLE_2R), "--quiet", "--out", str(out)], tmp_path,
                        at="paused before renaming trajectory.csv", signum=signal.SIGTERM,
                        env={"PLANNER_PAUSE_BEFORE_RENAME": "trajectory.csv"})
    assert_interrupted(outcome, signal.SIGTERM, "writing trajectory.csv")
    assert json.loads((out / "solution.json").read_text())["status"] == "optimal"
    assert (out / "trajectory.csv").read_text() == "old\n"
    assert (out / "coordinates.png").read_text() == "old\n"
    assert sorted(p.name for p in out.iterdir()) == ["coordinates.png", "solution.json",
                                                     "trajectory.csv"]


def test_writing_coupling_maps(tmp_path):
    """Another verb, another writer: ``map`` held before maps.npz is renamed into place."""
    out = tmp_path / "maps"
    outcome = interrupt(["map", str(FLEXIBLE_2R), "--joints", "joint1", "joint2", "--grid", "5",
                         "--out", str(out)], tmp_path, at="paused before renaming maps.npz",
                        signum=signal.SIGINT, env={"PLANNER_PAUSE_BEFORE_RENAME": "maps.npz"})
    assert_interrupted(outcome, signal.SIGINT, "writing maps.npz")
    assert not out.exists()
    assert not temporaries(tmp_path)
