"""Compile CasADi functions to C with the system compiler, cached on disk by content.

``compiled(function)`` returns an equivalent ``casadi.Function`` backed by a shared library built
with ``cc -O1 -fno-tree-dominator-opts`` (gcc's dominator optimizations are superlinear on
CasADi's long straight-line code: 48 s instead of 6 s for the spatial model's per-point Hessian,
for the same speed); the library is cached under ``$PLANNER_CACHE`` (default ``~/.cache/planner``)
keyed by the SHA-256 of the function's serialization, so the compile is paid once per distinct
function. The compile runs in a scratch folder beside the cache entries, each library renamed
into place when complete; an interrupt terminates the compilers and removes the folder
(``planner.interrupts``), so that no partial entry is ever cached. Where no C compiler is
available, ``compiler_available()`` says so and callers keep the interpreted function.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
from contextlib import ExitStack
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


def library_path(function: ca.Function, flags: tuple[str, ...] = FLAGS) -> Path:
    """Where the compiled library of ``function`` is cached (keyed by its serialization)."""
    digest = hashlib.sha256(function.serialize().encode() + " ".join(flags).encode())
    return cache_dir() / f"{function.name()}_{digest.hexdigest()[:24]}.so"


def is_cached(function: ca.Function, flags: tuple[str, ...] = FLAGS) -> bool:
    return library_path(function, flags).exists()


def compiled(function: ca.Function, flags: tuple[str, ...] = FLAGS) -> ca.Function:
    """The same function, compiled to C (or loaded from the cache)."""
    return compiled_many([function], flags)[0]


def compiled_many(functions: list[ca.Function], flags: tuple[str, ...] = FLAGS
                  ) -> list[ca.Function]:
    """Compile several functions at once (one compiler process each, in parallel)."""
    libraries = [library_path(f, flags) for f in functions]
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
