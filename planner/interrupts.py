"""Interrupts and atomic outputs: SIGINT or SIGTERM ends any verb within a fraction of a second,
and no output file, result folder or cache entry is ever left half-written.

- ``run(work, label)``: the command line runs each verb's work in a worker thread while the main
  thread waits in short joins. Python runs signal handlers only in the main thread, between its
  bytecodes; the worker may sit for seconds in IPOPT or wait for the C compiler, the main thread
  never does. The handler terminates the registered child processes (each one's whole process
  group), removes the registered temporaries, prints one line (``planner: interrupted by SIGINT
  while compiling C code``) and exits 130 (SIGINT) or 143 (SIGTERM) at once, without unwinding
  the worker (``os._exit``).
- ``atomic_path(path)``: where to write ``path``'s new content: the same file name in a
  temporary sibling folder, renamed into place when the block ends without an error, removed
  otherwise (and by an interrupt). ``write_text`` and ``write_bytes`` use it.
- ``staged_directory(path)``: a folder that does not exist yet is written as a temporary
  sibling and renamed into place at the end, so that it appears complete or not at all; an
  existing folder is written in place, each file replaced atomically (old complete files or
  new complete ones).
- ``temporary_directory()``, ``child(args)``, ``run_child(args)``, ``move_into_place(src, dst)``:
  a scratch folder, a child process (in its own process group) and a rename that an interrupt
  cleans up or refuses.
- ``activity(label)``: what the work is doing, for the interrupt's line.
- ``append_line(handle, line)``: a line appended to a log and flushed whole, or not at all.
- ``on_interrupt(hook)``: what an interrupt also does before its line (end a progress line).

After an interrupt the worker may run on for the few milliseconds until the exit; whatever it
then tries to create, rename or start raises ``InterruptedWorkError`` (the check and the
registration share one lock with the handler), so nothing appears after the clean-up.

Two environment variables exist for the tests: ``PLANNER_PHASE_LOG`` (a file: every
``activity`` appends its label as a line, a pause below appends ``paused before renaming
NAME``) and ``PLANNER_PAUSE_BEFORE_RENAME`` (a file or folder name: renaming an output of that
name into place waits 30 s first, so that a test can interrupt between the temporary write and
the rename).
"""

from __future__ import annotations

import os
import secrets
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

from planner.errors import EXIT_SIGINT, EXIT_SIGTERM

T = TypeVar("T")

EXIT_CODES = {signal.SIGINT: EXIT_SIGINT, signal.SIGTERM: EXIT_SIGTERM}
POLL_S = 0.05  # the main thread's join interval
LOCK_WAIT_S = 0.25  # the handler's longest wait for the worker's rename or registration
PAUSE_S = 30.0  # PLANNER_PAUSE_BEFORE_RENAME

_lock = threading.Lock()
_temporaries: set[Path] = set()
_children: set[subprocess.Popen] = set()
_activities: list[str] = []
_phases: dict[str, float] = {}
_interrupted: list[int] = []  # the signal, once one arrived
_hooks: list[Callable[[], None]] = []  # run by the handler before its line (on_interrupt)


class InterruptedWorkError(Exception):
    """Raised in the worker when it tries to create or rename something after an interrupt."""


def check() -> None:
    """Raise ``InterruptedWorkError`` after an interrupt (under the lock: refuse to create,
    rename or start anything)."""
    if _interrupted:
        raise InterruptedWorkError(f"interrupted by {signal.Signals(_interrupted[0]).name}")


# -- the interrupt ------------------------------------------------------------------------------

def run(work: Callable[[], T], label: str, *, restore: bool = True) -> T:
    """``work()`` in a worker thread, SIGINT and SIGTERM handled meanwhile (see the module's
    docstring); its result, or its exception re-raised. Outside the main thread: ``work()``.
    ``restore=False`` (the command line, whose process ends with the work): a signal after the
    work still ends the process with one line, instead of the handlers found before."""
    if threading.current_thread() is not threading.main_thread():
        with activity(label):
            return work()
    outcome: dict[str, Any] = {}

    def target() -> None:
        try:
            with activity(label):
                outcome["value"] = work()
        except BaseException as error:  # re-raised in the main thread
            outcome["error"] = error

    previous = {signum: signal.signal(signum, _on_signal) for signum in EXIT_CODES
                if signal.getsignal(signum) is not signal.SIG_IGN}  # as a background job
    worker = threading.Thread(target=target, name="planner-work", daemon=True)
    try:
        worker.start()
        while worker.is_alive():
            worker.join(POLL_S)
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, (signal.SIG_DFL if handler is None else handler) if restore
                          else _on_late_signal)
    if "error" in outcome:
        raise outcome["error"]
    return outcome["value"]


def _on_signal(signum: int, frame: Any) -> None:
    if _interrupted:  # a second signal while the first one's clean-up runs
        return
    locked = _lock.acquire(timeout=LOCK_WAIT_S)
    _interrupted.append(signum)
    if locked:
        _lock.release()
    what = _activities[-1] if _activities else "starting"
    _flush()
    for hook in list(_hooks):
        with suppress(Exception):  # the exit goes ahead whatever a hook does
            hook()
    sys.stderr = open(os.devnull, "w")  # noqa: SIM115  the worker's last words: not a line
    for process in list(_children):
        _terminate(process)
    for path in list(_temporaries):
        _remove(path)
    os.write(2, f"planner: interrupted by {signal.Signals(signum).name} while {what}\n"
             .encode())
    os._exit(EXIT_CODES.get(signum, 128 + signum))


def _on_late_signal(signum: int, frame: Any) -> None:
    """A signal once the work has ended (its files complete), as the process exits: what it
    printed is flushed first."""
    _flush()
    os.write(2, f"planner: interrupted by {signal.Signals(signum).name} while exiting (the "
             "command had finished)\n".encode())
    os._exit(EXIT_CODES.get(signum, 128 + signum))


def _flush() -> None:
    """Flush what the work printed, unless a stream is blocked (a full pipe): then give up."""
    def flush() -> None:
        for stream in (sys.stdout, sys.stderr):
            with suppress(Exception):  # a closed or re-entered stream: nothing to save
                stream.flush()

    flusher = threading.Thread(target=flush, daemon=True)
    flusher.start()
    flusher.join(0.2)


@contextmanager
def activity(label: str) -> Iterator[None]:
    """Name what the block does (the interrupt's line names the innermost); its wall time is
    added to ``phase_seconds()[label]``."""
    _activities.append(label)
    _log(label)
    start = time.perf_counter()
    try:
        yield
    finally:
        _phases[label] = _phases.get(label, 0.0) + time.perf_counter() - start
        _activities.pop()


def phase_seconds() -> dict[str, float]:
    """Wall time spent in each activity so far in this process (nested ones included in
    their parents'), for the benchmarks' first-solve phases."""
    return dict(_phases)


@contextmanager
def on_interrupt(hook: Callable[[], None]) -> Iterator[None]:
    """Within the block, an interrupt runs ``hook()`` before its line (e.g. to end a progress
    line that the terminal shows: write to fd 2, ``sys.stderr`` is closed by then)."""
    _hooks.append(hook)
    try:
        yield
    finally:
        _hooks.remove(hook)


def _log(line: str) -> None:
    log = os.environ.get("PLANNER_PHASE_LOG")
    if log:
        with suppress(OSError), open(log, "a") as handle:
            handle.write(line + "\n")


def _pause(target: Path) -> None:
    if os.environ.get("PLANNER_PAUSE_BEFORE_RENAME") == target.name:
        _log(f"paused before renaming {target.name}")
        time.sleep(PAUSE_S)


# -- temporaries --------------------------------------------------------------------------------

def _new_sibling(target: Path) -> Path:
    """Under the lock: a new empty folder ``.NAME.XXXXXXXX.tmp`` beside ``target`` (the umask's
    permissions, unlike ``mkdtemp``: it may become a result folder), registered."""
    check()
    target.parent.mkdir(parents=True, exist_ok=True)
    while True:
        folder = target.parent / f".{target.name}.{secrets.token_hex(4)}.tmp"
        try:
            folder.mkdir()
        except FileExistsError:
            continue
        _temporaries.add(folder)
        return folder


def _remove(path: Path) -> None:
    """Remove a temporary (retried: a writer may still add a file while the tree goes)."""
    for _ in range(5):
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path, ignore_errors=True)
        else:
            path.unlink(missing_ok=True)
        if not os.path.lexists(path):
            return


def _release(path: Path) -> None:
    """A temporary the work is done with: removed, unless an interrupt's clean-up owns it."""
    if not _interrupted:
        _remove(path)
    with _lock:
        if not _interrupted:
            _temporaries.discard(path)


def move_into_place(source: str | Path, target: str | Path) -> None:
    """``os.replace``, refused after an interrupt."""
    with _lock:
        check()
        os.replace(source, target)


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Where to write ``path``: the same name in a temporary sibling folder; renamed into place
    when the block ends without an error, removed otherwise."""
    target = Path(path)
    with _lock:
        folder = _new_sibling(target)
    try:
        with activity(f"writing {target.name}"):
            yield folder / target.name
            _pause(target)
            move_into_place(folder / target.name, target)
    finally:
        _release(folder)


def append_line(handle, line: str) -> None:
    """Append ``line`` and a newline to an open text file and flush it, under the interrupt's
    lock: an interrupt never leaves half a line (a log of finished work that is read back)."""
    with _lock:
        check()
        handle.write(line + "\n")
        handle.flush()


def write_text(path: str | Path, text: str) -> Path:
    """Write a text file atomically."""
    with atomic_path(path) as temporary:
        temporary.write_text(text)
    return Path(path)


def write_bytes(path: str | Path, data: bytes) -> Path:
    """Write a binary file atomically."""
    with atomic_path(path) as temporary:
        temporary.write_bytes(data)
    return Path(path)


@dataclass(frozen=True)
class Stage:
    """A folder being written: ``path`` (write here), ``target`` (where it ends up)."""

    path: Path
    target: Path

    def final(self, path: str | Path) -> Path:
        """Where a file written under ``path`` ends up."""
        return self.target / Path(path).relative_to(self.path)


@contextmanager
def staged_directory(path: str | Path) -> Iterator[Stage]:
    """A result folder: a new one is written as a temporary sibling and renamed into place at
    the end (complete or not at all); an existing one is written in place."""
    target = Path(path)
    if target.is_dir():
        yield Stage(target, target)
        return
    with _lock:
        folder = _new_sibling(target)
    try:
        with activity(f"writing {target.name}/"):
            yield Stage(folder, target)
            _pause(target)
            with _lock:
                check()
                _commit(folder, target)
    finally:
        _release(folder)


def _commit(folder: Path, target: Path) -> None:
    """Rename a staged folder into place; merged file by file where ``target`` appeared
    meanwhile."""
    try:
        os.rename(folder, target)  # also onto an empty folder
    except OSError:
        if not target.is_dir():
            raise
        for entry in folder.iterdir():
            if entry.is_dir() and (target / entry.name).is_dir():
                _commit(entry, target / entry.name)
            else:
                os.replace(entry, target / entry.name)


@contextmanager
def temporary_directory(parent: str | Path | None = None) -> Iterator[Path]:
    """A scratch folder (in ``parent``, default the system's), removed at the end or by an
    interrupt."""
    with _lock:
        check()
        folder = Path(tempfile.mkdtemp(dir=parent))
        _temporaries.add(folder)
    try:
        yield folder
    finally:
        _release(folder)


# -- child processes ----------------------------------------------------------------------------

@contextmanager
def child(args: list[str], **options: Any) -> Iterator[subprocess.Popen]:
    """A child process in its own process group (``subprocess.Popen`` options), terminated with
    its own children by an interrupt, or when the block ends early."""
    with _lock:
        check()
        # its own process group (a terminal's Ctrl-C reaches only us), in our session: a
        # new session is a new scheduler autogroup, which gets an equal share of the cores
        # whatever its nice value (a background compile slowed P3's first solve 2.0 -> 5.6 s)
        process = subprocess.Popen(args, process_group=0, **{"stdin": subprocess.DEVNULL,
                                                             **options})
        _children.add(process)
    try:
        yield process
    finally:
        if process.poll() is None and not _interrupted:
            _terminate(process)
            process.wait()
        with _lock:
            _children.discard(process)


def run_child(args: list[str], *, timeout: float | None = None, **options: Any
              ) -> subprocess.CompletedProcess:
    """``subprocess.run(args, capture_output=True, ...)`` through ``child``."""
    with child(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, **options) as process:
        out, err = process.communicate(timeout=timeout)
    return subprocess.CompletedProcess(args, process.returncode, out, err)


def _terminate(process: subprocess.Popen) -> None:
    with suppress(ProcessLookupError, PermissionError):
        os.killpg(process.pid, signal.SIGTERM)
