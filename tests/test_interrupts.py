"""The atomic writes and the worker of ``planner.interrupts``, in process (the signals themselves
are sent to real processes in tests/cli/test_signals.py)."""

from __future__ import annotations

import os
import subprocess
import sys
import threading

import pytest

from planner import interrupts


def test_a_file_appears_complete_or_not_at_all(tmp_path):
    target = tmp_path / "deep" / "report.json"
    with interrupts.atomic_path(target) as temporary:
        temporary.write_text("new")
        assert temporary.name == target.name and temporary.parent.parent == target.parent
        assert not target.exists()
    assert target.read_text() == "new"
    with pytest.raises(ValueError), interrupts.atomic_path(target) as temporary:
        temporary.write_text("half")
        raise ValueError("the writer failed")
    assert target.read_text() == "new"
    assert sorted(p.name for p in target.parent.iterdir()) == ["report.json"]


def test_a_new_folder_appears_at_the_end(tmp_path):
    target = tmp_path / "results"
    with interrupts.staged_directory(target) as stage:
        interrupts.write_text(stage.path / "a.txt", "a")
        interrupts.write_text(stage.path / "sub" / "b.txt", "b")
        assert not target.exists()
        assert stage.final(stage.path / "sub" / "b.txt") == target / "sub" / "b.txt"
    assert (target / "a.txt").read_text() == "a" and (target / "sub" / "b.txt").read_text() == "b"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results"]


def test_a_failed_new_folder_leaves_nothing(tmp_path):
    with pytest.raises(RuntimeError), interrupts.staged_directory(tmp_path / "results") as stage:
        interrupts.write_text(stage.path / "a.txt", "a")
        raise RuntimeError("the verb failed half-way")
    assert list(tmp_path.iterdir()) == []


def test_an_existing_folder_is_written_in_place(tmp_path):
    (tmp_path / "old.txt").write_text("old")
    with interrupts.staged_directory(tmp_path) as stage:
        assert stage.path == tmp_path
        interrupts.write_text(stage.path / "new.txt", "new")
        assert (tmp_path / "new.txt").read_text() == "new"
    assert (tmp_path / "old.txt").read_text() == "old"


def test_a_folder_created_meanwhile_is_merged(tmp_path):
    target = tmp_path / "results"
    with interrupts.staged_directory(target) as stage:
        interrupts.write_text(stage.path / "a.txt", "new")
        target.mkdir()
        (target / "a.txt").write_text("someone else's")
        (target / "b.txt").write_text("b")
    assert (target / "a.txt").read_text() == "new" and (target / "b.txt").read_text() == "b"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results"]


def test_a_child_is_terminated_when_the_block_fails(tmp_path):
    with pytest.raises(KeyError), interrupts.child([sys.executable, "-c",
                                                    "import time; time.sleep(60)"]) as process:
        raise KeyError("no")
    assert process.returncode is not None
    done = interrupts.run_child([sys.executable, "-c", "print('hi')"], text=True, timeout=30)
    assert done.returncode == 0 and done.stdout == "hi\n"
    with pytest.raises(subprocess.TimeoutExpired):
        interrupts.run_child([sys.executable, "-c", "import time; time.sleep(60)"], timeout=0.5)


def test_the_worker_returns_and_raises():
    assert interrupts.run(lambda: threading.current_thread().name, "a test") == "planner-work"
    with pytest.raises(ZeroDivisionError):
        interrupts.run(lambda: 1 / 0, "a test")
    result = []
    thread = threading.Thread(target=lambda: result.append(interrupts.run(lambda: 7, "off main")))
    thread.start()
    thread.join()
    assert result == [7]


LATE = """
import os, signal, sys, time
from planner import interrupts
interrupts.run(lambda: print("the work's output"), "the work", restore={restore})
os.kill(os.getpid(), signal.SIGINT)
time.sleep(5)
print("ran on")
"""


def test_a_signal_after_the_work_is_still_one_line():
    """The command line keeps its handlers to the exit (``restore=False``): a SIGINT after
    the work ends the process at once, 130 and one line, what the work printed flushed first
    (stdout a pipe: Python buffers it); with the handlers restored (a caller in Python),
    Python's own KeyboardInterrupt comes back."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    late = subprocess.run([sys.executable, "-c", LATE.format(restore=False)],
                          capture_output=True, text=True, timeout=60, env=env)
    assert late.returncode == 130 and late.stdout == "the work's output\n"
    assert late.stderr.strip() == ("planner: interrupted by SIGINT while exiting (the command "
                                   "had finished)")
    restored = subprocess.run([sys.executable, "-c", LATE.format(restore=True)],
                              capture_output=True, text=True, timeout=60)
    assert "KeyboardInterrupt" in restored.stderr
