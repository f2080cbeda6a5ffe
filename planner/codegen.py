"""Compile CasADi functions to C with the system compiler, cached on disk by content.

``compiled(function)`` returns an equivalent ``casadi.Function`` backed by a shared library built
with ``cc -O2``; the library is cached under ``$PLANNER_CACHE`` (default ``~/.cache/planner``)
keyed by the SHA-256 of the generated C source, so the compile is paid once per distinct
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


def compiled(function: ca.Function, flags: tuple[str, ...] = ("-O2",)) -> ca.Function:
    """The same function, compiled (or loaded from the cache)."""
    cc = compiler()
    if cc is None:
        raise RuntimeError("no C compiler found (set CC)")
    with tempfile.TemporaryDirectory() as tmp:
        c_name = f"{function.name()}.c"
        generator = ca.CodeGenerator(c_name, {"with_header": False})
        generator.add(function)
        source_path = Path(tmp) / c_name
        generator.generate(f"{tmp}/")
        source = source_path.read_text()
    digest = hashlib.sha256((source + " ".join(flags)).encode()).hexdigest()[:20]
    library = cache_dir() / f"{function.name()}_{digest}.so"
    if not library.exists():
        with tempfile.TemporaryDirectory(dir=cache_dir()) as tmp:
            c_file = Path(tmp) / c_name
            c_file.write_text(source)
            out = Path(tmp) / library.name
            subprocess.run([cc, *flags, "-shared", "-fPIC", "-o", str(out), str(c_file), "-lm"],
                           check=True, capture_output=True)
            os.replace(out, library)  # atomic: concurrent builders agree
    return ca.external(function.name(), str(library))
