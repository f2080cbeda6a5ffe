"""Compile CasADi functions to C with the system compiler, cached on disk by content.

``compiled(function)`` returns an equivalent ``casadi.Function`` backed by a shared library built
with ``cc -O1 -fno-tree-dominator-opts`` (gcc's dominator optimizations are superlinear on
CasADi's long straight-line code: 48 s instead of 6 s for the spatial model's per-point Hessian,
for the same speed); the library is cached under ``$PLANNER_CACHE`` (default ``~/.cache/planner``)
keyed by the SHA-256 of the function's serialization (or, for a function ``derived`` from a
smaller one, of that one's and the derivation's), so the compile is paid once per distinct
function. The compile runs in a scratch folder beside the cache entries, each library renamed
into place when complete; an interrupt terminates the compilers and removes the folder
(``planner.interrupts``), so that no partial entry is ever cached. Where no C compiler is
available, ``compiler_available()`` says so and callers keep the interpreted function.

``compile_in_background(functions)`` keeps the compile off a first solve's critical path: it
writes the functions' serializations beside the cache and starts a detached
``python -m planner.codegen`` that compiles them into the cache, for the next build (and for a
built problem's next solve, which looks again). One pending marker per library keeps two
processes from compiling the same one. ``compile_later(functions)`` queues them instead, to
start when the foreground work ends (the outermost ``foreground()`` block: a solve, a CLI
command; or ``start_queued()``, or the process's exit): on this 2-core machine a compile at
nice 19 beside a solve still slows it 1.8x (Kinova's interpreted IPOPT iterations 67 -> 120 ms,
its first solve 4.4 -> 7.3 s: the compilers take the cores' caches and memory bandwidth).
Nothing starts in the background under CI (``CI`` set) or with
``PLANNER_BACKGROUND_COMPILE=0``; ``=1`` allows it even there.
"""

from __future__ import annotations

import atexit
import hashlib
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections import OrderedDict
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager, suppress
from pathlib import Path

import casadi as ca

from planner import interrupts


def cache_dir() -> Path:
    root = os.environ.get("PLANNER_CACHE") or Path.home() / ".cache" / "planner"
    path = Path(root) / f"casadi-{ca.__version__}"
    path.mkdir(parents=True, exist_ok=True)
    return path


def compiler() -> str | None:
    return os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")


def compiler_available() -> bool:
    return compiler() is not None


FLAGS = ("-O1", "-fno-tree-dominator-opts")
_queue_lock = threading.Lock()


_serialized: OrderedDict[int, tuple[ca.Function, str]] = OrderedDict()  # by id, the function
SERIALIZED_KEPT = 16  # held, so that its id is not reused; the most recent ones only


def serialized(function: ca.Function) -> str:
    """``function.serialize()``, once per function object while it is among the last few asked
    for (Kinova's four per-point functions: 60 ms each time; a build asks twice or more)."""
    key = id(function)
    with _queue_lock:
        if key in _serialized:
            _serialized.move_to_end(key)
            return _serialized[key][1]
    text = function.serialize()
    with _queue_lock:
        _serialized[key] = (function, text)
        while len(_serialized) > SERIALIZED_KEPT:
            _serialized.popitem(last=False)
    return text


_derived: dict[int, tuple[ca.Function, str]] = {}  # by id, the function and its key text


def derived(function: ca.Function, source: ca.Function, recipe: str) -> ca.Function:
    """Record that ``function`` is ``recipe`` applied to ``source`` (e.g. the Hessian of a
    small per-point function): its cache key is then the recipe and the source's serialization
    instead of its own, which costs more the larger it is (Panda's four per-point derivatives,
    51-84 k instructions: 80-120 ms per build; their sources serialize in ~1 ms). The recipe
    must name everything else the function depends on (the code that derives it)."""
    _derived[id(function)] = (function, f"{recipe}\n{serialized(source)}")
    return function


def fingerprint(function: ca.Function) -> str:
    """What the cache keys ``function`` by: its derivation (``derived``) or its serialization."""
    entry = _derived.get(id(function))
    if entry is not None and entry[0] is function:
        return entry[1]
    return serialized(function)


def library_path(function: ca.Function, flags: tuple[str, ...] = FLAGS) -> Path:
    """Where the compiled library of ``function`` is cached (keyed by its ``fingerprint``)."""
    digest = hashlib.sha256(fingerprint(function).encode() + " ".join(flags).encode())
    return cache_dir() / f"{function.name()}_{digest.hexdigest()[:24]}.so"


def is_cached(function: ca.Function, flags: tuple[str, ...] = FLAGS) -> bool:
    return library_path(function, flags).exists()


def compiled(function: ca.Function, flags: tuple[str, ...] = FLAGS) -> ca.Function:
    """The same function, compiled to C (or loaded from the cache)."""
    return compiled_many([function], flags)[0]


def compiled_many(functions: list[ca.Function], flags: tuple[str, ...] = FLAGS,
                  libraries: list[Path] | None = None) -> list[ca.Function]:
    """Compile several functions at once (one compiler process each, in parallel), into
    ``libraries`` (default: their ``library_path``)."""
    libraries = libraries or [library_path(f, flags) for f in functions]
    missing = [(f, lib) for f, lib in zip(functions, libraries, strict=True) if not lib.exists()]
    if missing:
        cc = compiler()
        if cc is None:
            raise RuntimeError("no C compiler found (set CC)")
        with interrupts.activity("compiling C code"), \
                interrupts.temporary_directory(cache_dir()) as tmp, ExitStack() as children:
            jobs = []
            for function, library in missing:
                c_file = tmp / f"{library.stem}.c"
                generator = ca.CodeGenerator(c_file.name, {"with_header": False})
                generator.add(function)
                generator.generate(f"{tmp}/")
                out = tmp / library.name
                process = children.enter_context(interrupts.child(
                    [cc, *flags, "-shared", "-fPIC", "-o", str(out), str(c_file), "-lm"],
                    stdout=subprocess.DEVNULL, stderr=subprocess.PIPE))
                jobs.append((process, out, library))
            for process, out, library in jobs:
                _, error = process.communicate()
                interrupts.check()  # a compiler ended by an interrupt is not a failure
                if process.returncode != 0:
                    raise RuntimeError(f"compiling {library.stem} failed: {error.decode()[:500]}")
                interrupts.move_into_place(out, library)  # atomic: concurrent builders agree
    return [ca.external(f.name(), str(lib)) for f, lib in zip(functions, libraries, strict=True)]


PENDING_TTL_S = 120.0  # a pending marker not touched for this long is a compile that died
HEARTBEAT_S = 20.0  # how often the background compile touches its markers
NICE_ENV = "PLANNER_BACKGROUND_NICE"  # its nice value (default 19; the tests use 0)


def background_allowed() -> bool:
    """Whether a compile may run in the background (not under CI unless asked for)."""
    setting = os.environ.get("PLANNER_BACKGROUND_COMPILE")
    if setting is not None:
        return setting.strip() not in ("", "0", "false", "no")
    return not os.environ.get("CI")


def pending_path(library: Path) -> Path:
    return library.with_suffix(".pending")


def library_of(marker: Path) -> Path:
    """The library a pending marker (``pending_path``) stands for."""
    return marker.with_suffix(".so")


def failed_path(library: Path) -> Path:
    return library.with_suffix(".failed")


def is_pending(library: Path) -> bool:
    """A background compile of ``library`` is under way (its marker is fresh)."""
    try:
        age = time.time() - pending_path(library).stat().st_mtime
    except FileNotFoundError:
        return False
    return age < PENDING_TTL_S


def compile_in_background(functions: list[ca.Function], flags: tuple[str, ...] = FLAGS
                          ) -> list[Path]:
    """Start a detached process compiling the functions not yet cached nor pending (nor failed
    before: its ``.failed`` file says why; remove it to try again); returns the libraries of all
    the functions."""
    libraries = [library_path(f, flags) for f in functions]
    todo = [(f, lib) for f, lib in zip(functions, libraries, strict=True)
            if not lib.exists() and not is_pending(lib) and not failed_path(lib).exists()]
    if not todo or compiler() is None:
        return libraries
    markers = []
    for function, library in todo:
        marker = pending_path(library)
        if marker.exists():
            marker.unlink(missing_ok=True)  # stale (not pending): its compile died
        try:  # claimed atomically: one compile per library, however many processes ask
            descriptor = os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            continue
        with os.fdopen(descriptor, "w") as handle:
            handle.write(serialized(function))  # the marker holds the function to compile
        markers.append(str(marker))
    if not markers:
        return libraries
    # its own process group (a Ctrl-C of the solve does not reach it) but the same session:
    # with the kernel's autogroups a new session would share the cores equally with the solve
    # whatever its nice value (measured: P3's first solve 2.0 -> 5.6 s)
    subprocess.Popen([sys.executable, "-m", "planner.codegen", *flags, "--", *markers],
                     process_group=0, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                     stderr=subprocess.DEVNULL, close_fds=True)
    return libraries


_queued: dict[Path, tuple[ca.Function, tuple[str, ...]]] = {}  # by library, in order
_holds = threading.local()  # each thread's open foreground() blocks
_at_exit = [False]


def compile_later(functions: list[ca.Function], flags: tuple[str, ...] = FLAGS) -> list[Path]:
    """Queue the functions for a background compile (``compile_in_background``) that starts when
    the next outermost ``foreground()`` block ends (a build queues, its first solve starts the
    compile), at ``start_queued()``, or at the process's exit; returns their libraries."""
    libraries = [library_path(f, flags) for f in functions]
    with _queue_lock:
        for function, library in zip(functions, libraries, strict=True):
            _queued.setdefault(library, (function, flags))
        if not _at_exit[0]:
            atexit.register(start_queued)  # a build never solved: compiled for the next run
            _at_exit[0] = True
    return libraries


@contextmanager
def foreground() -> Iterator[None]:
    """Hold queued background compiles while the block runs (nested blocks: until this
    thread's outermost one ends), then start them."""
    _holds.depth = getattr(_holds, "depth", 0) + 1
    try:
        yield
    finally:
        _holds.depth -= 1
        if _holds.depth == 0:
            start_queued()


def start_queued() -> None:
    """Start the queued compiles now (one detached process per flag set), where a background
    compile is still allowed (else they are dropped: the next run's build asks again)."""
    with _queue_lock:
        queued = list(_queued.values())
        _queued.clear()
    if not background_allowed():
        return
    for flags in dict.fromkeys(f for _, f in queued):
        with suppress(OSError):  # e.g. at exit, the cache gone: the next run compiles
            compile_in_background([function for function, f in queued if f == flags], flags)


def coming(library: Path) -> bool:
    """Whether ``library`` exists or a compile of it is under way."""
    return library.exists() or is_pending(library)


def _compile_pending(flags: tuple[str, ...], markers: list[Path]) -> None:
    """The background process: compile each marker's function, then remove the marker; a
    failure is left in a ``.failed`` file beside it (so that it is not retried every run)."""
    os.nice(int(os.environ.get(NICE_ENV, "19")))  # the solve that started it comes first
    signal.signal(signal.SIGHUP, signal.SIG_IGN)  # outlives the terminal of its solve
    done = threading.Event()

    def heartbeat() -> None:  # fresh markers: nobody takes this compile for dead
        while not done.wait(HEARTBEAT_S):
            for marker in markers:
                with suppress(OSError):
                    os.utime(marker)

    threading.Thread(target=heartbeat, daemon=True).start()
    try:
        functions = [ca.Function.deserialize(marker.read_text()) for marker in markers]
        # where the starting process looks (a derived function's key is not its serialization)
        compiled_many(functions, flags, [library_of(marker) for marker in markers])
    except (RuntimeError, OSError) as error:
        for marker in markers:
            failed_path(marker).write_text(f"{error}\n")
    finally:
        done.set()
        for marker in markers:
            marker.unlink(missing_ok=True)


if __name__ == "__main__":
    split = sys.argv.index("--")
    _compile_pending(tuple(sys.argv[1:split]), [Path(a) for a in sys.argv[split + 1:]])
