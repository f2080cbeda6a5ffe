"""Compile CasADi functions to C with the system compiler, cached on disk by content.

``compiled(function)`` returns an equivalent ``casadi.Function`` backed by a shared library built
with ``cc -O1``; the library is cached under ``$PLANNER_CACHE`` (default ``~/.cache/planner``)
keyed by the SHA-256 of the function's serialization, so the compile is paid once per distinct
function. Where no C compiler is available, ``compiler_available()`` says so and callers keep
the interpreted function.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca


def cache_dir() -> Path:
    root = os.environ.get("PLANNER_CACHE") or Path.home() / ".cache" / "planner"
    path = Path(root) / f"casadi-{ca.__version__}"
    path.mkdir(parents=True, exist_ok=True)
    return path


def compiler() -> str | None:
    return os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")


def compiler_available() -> bool:
    return compiler() is not None


def library_path(function: ca.Function, flags: tuple[str, ...] = ("-O1",)) -> Path:
    """Where the compiled library of ``function`` is cached (keyed by its serialization)."""
    digest = hashlib.sha256(function.serialize().encode() + " ".join(flags).encode())
    return cache_dir() / f"{function.name()}_{digest.hexdigest()[:24]}.so"


def is_cached(function: ca.Function, flags: tuple[str, ...] = ("-O1",)) -> bool:
    return library_path(function, flags).exists()


def compiled(function: ca.Function, flags: tuple[str, ...] = ("-O1",)) -> ca.Function:
    """The same function, compiled to C (or loaded from the cache)."""
    library = library_path(function, flags)
    if not library.exists():
        cc = compiler()
        if cc is None:
            raise RuntimeError("no C compiler found (set CC)")
        with tempfile.TemporaryDirectory(dir=cache_dir()) as tmp:
            c_name = f"{function.name()}.c"
            generator = ca.CodeGenerator(c_name, {"with_header": False})
            generator.add(function)
            generator.generate(f"{tmp}/")
            out = Path(tmp) / library.name
            subprocess.run([cc, *flags, "-shared", "-fPIC", "-o", str(out),
                            str(Path(tmp) / c_name), "-lm"], check=True, capture_output=True)
            os.replace(out, library)  # atomic: concurrent builders agree
    return ca.external(function.name(), str(library))
