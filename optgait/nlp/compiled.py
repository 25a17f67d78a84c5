"""CasADi functions compiled to a shared library once per machine, kept in a disk cache.

CasADi's own ``jit`` compiles at every solver creation. The per-node functions of the
``banded`` backend are small and the same for every problem of one structure, so here the
generated C source is hashed and the library is built once under
``$OPTGAIT_CACHE_DIR`` (default ``~/.cache/optgait``), then loaded with ``casadi.external``
by every later process. The library is written to a temporary name and renamed into
place, so concurrent processes (sweep workers) never load a half-written file.

Without a C compiler (``cc``, or ``$CC``) the functions stay interpreted by CasADi's virtual
machine; :func:`compile_functions` then returns them unchanged and says so.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

FLAGS = ("-O2", "-fPIC", "-shared", "-w")
"""Compiler flags: -O2 compiles a node function in about a second and runs it several times
faster than CasADi's virtual machine (``benchmarks/nlp_scaling.py``)."""


def cache_dir() -> Path:
    """Where compiled libraries are kept.

    ``$OPTGAIT_CACHE_DIR``, else ``~/.cache/optgait``, else (no writable home) a directory in
    the system's temporary directory.
    """
    root = os.environ.get("OPTGAIT_CACHE_DIR")
    if root:
        return Path(root)
    home = Path.home() / ".cache" / "optgait"
    try:
        home.mkdir(parents=True, exist_ok=True)
        return home
    except OSError:
        return Path(tempfile.gettempdir()) / f"optgait-{os.getuid()}"


def compiler() -> str | None:
    """The C compiler to use, or None when there is none."""
    return shutil.which(os.environ.get("CC", "cc"))


def compile_functions(functions: list[ca.Function], name: str) -> tuple[list[ca.Function], bool]:
    """``functions`` loaded from a compiled library, and whether they are compiled.

    The library is built now unless cached. Without a C compiler the functions are returned
    as they are, with False.
    """
    cc = compiler()
    if cc is None:
        return functions, False
    generator = ca.CodeGenerator(name, {"with_header": False})
    for fun in functions:
        generator.add(fun)
    source = generator.dump()
    key = hashlib.sha256("\n".join([ca.CasadiMeta.version(), cc, *FLAGS, source]).encode()
                         ).hexdigest()
    library = cache_dir() / "compiled" / f"{name}_{key[:20]}.so"
    if not library.exists():
        _build(source, library, cc)
    return [ca.external(fun.name(), str(library)) for fun in functions], True


def _build(source: str, library: Path, cc: str) -> None:
    """Compile ``source`` into ``library`` atomically."""
    library.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=library.parent) as tmp:
        c_file = Path(tmp) / "functions.c"
        c_file.write_text(source)
        out = Path(tmp) / library.name
        result = subprocess.run([cc, *FLAGS, str(c_file), "-o", str(out), "-lm"],
                                capture_output=True, text=True, check=False)
        if result.returncode != 0:
            raise RuntimeError(f"compiling the node functions with {cc} failed:\n"
                               f"{result.stderr[-2000:]}")
        os.replace(out, library)
