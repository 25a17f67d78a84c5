"""C compiled to a shared library once per machine, kept in a disk cache.

Two users: CasADi functions (:func:`compile_functions`) and optgait's own C kernels
(:func:`compile_source`, the banded LDL^T of :mod:`optgait.nlp.kernels`).

CasADi's own ``jit`` compiles at every solver creation. The per-node functions of the
``banded`` backend are small and the same for every problem of one structure, so here the
serialised functions are hashed and the library is built once under
``$OPTGAIT_CACHE_DIR`` (default ``~/.cache/optgait``), then loaded with ``casadi.external``
by every later process. The library is written to a temporary name and renamed into
place, so concurrent processes (sweep workers) never load a half-written file.

Without a C compiler (``cc``, or ``$CC``), without a writable cache directory, or when
compiling or loading fails, the functions stay interpreted by CasADi's virtual machine;
:func:`compile_functions` then returns them unchanged, says so with a warning (no compiler
or no cache directory: silently) and returns False.
"""

from __future__ import annotations

import hashlib
import os
import platform
import shlex
import shutil
import subprocess
import sys
import tempfile
import warnings
from pathlib import Path

import casadi as ca

FLAGS = ("-O2", "-fPIC", "-shared", "-w")
"""Compiler flags: -O2 compiles a node function in about a second and runs it several times
faster than CasADi's virtual machine (``benchmarks/nlp_scaling.py``)."""


CODEGEN = {"with_header": False}
"""CasADi code-generator options (part of the library's key)."""


def _private_dir(path: Path) -> Path | None:
    """``path`` created if needed, if it is a directory this user owns and can write."""
    try:
        path.mkdir(parents=True, exist_ok=True, mode=0o700)
    except OSError:
        return None
    if not os.access(path, os.W_OK | os.X_OK) or path.stat().st_uid != os.getuid():
        return None
    return path


def cache_dir() -> Path | None:
    """Where compiled libraries are kept, or None when nowhere is writable.

    ``$OPTGAIT_CACHE_DIR``, else ``~/.cache/optgait``, else (no writable home) a directory in
    the system's temporary directory, owned by this user and private to it (a library found
    there is loaded into the process, so nobody else may write it).
    """
    root = os.environ.get("OPTGAIT_CACHE_DIR")
    if root:
        return _private_dir(Path(root))
    home = _private_dir(Path.home() / ".cache" / "optgait")
    if home is not None:
        return home
    fallback = _private_dir(Path(tempfile.gettempdir()) / f"optgait-{os.getuid()}")
    if fallback is not None and fallback.stat().st_mode & 0o077:
        return None  # a directory others may write into: not one to load code from
    return fallback


def compiler() -> list[str] | None:
    """The C compiler command (``$CC`` may carry arguments, e.g. ``ccache gcc``), or None."""
    command = shlex.split(os.environ.get("CC", "cc"))
    if not command or shutil.which(command[0]) is None:
        return None
    return [shutil.which(command[0]) or command[0], *command[1:]]


def compile_functions(functions: list[ca.Function], name: str) -> tuple[list[ca.Function], bool]:
    """``functions`` loaded from a compiled library, and whether they are compiled.

    The library is built now unless cached. Without a C compiler, without a writable cache,
    or when compiling or loading fails, the functions are returned as they are, with False,
    and a warning says why.
    """
    cc = compiler()
    root = cache_dir()
    if cc is None or root is None:
        return functions, False
    # The generated source is a function of the serialised functions and CasADi's version:
    # hashing those is four times faster than generating the source (7 ms for the banded
    # backend's functions), which only a build needs.
    library = _library(root, name, cc, [ca.CasadiMeta.version(), repr(sorted(CODEGEN.items())),
                                        *(f.serialize() for f in functions)])
    try:
        if not library.exists():
            generator = ca.CodeGenerator(name, CODEGEN)
            for fun in functions:
                generator.add(fun)
            _build(generator.dump(), library, cc)
        return [ca.external(fun.name(), str(library)) for fun in functions], True
    except (OSError, RuntimeError) as exc:
        warnings.warn(f"optgait: the node functions run interpreted ({exc})", stacklevel=2)
        return functions, False


def compile_source(source: str, name: str) -> Path | None:
    """The shared library of the C ``source``, built now unless cached.

    None without a C compiler or a writable cache directory; a failed build raises
    ``RuntimeError`` (or ``OSError``), for the caller to fall back on.
    """
    cc = compiler()
    root = cache_dir()
    if cc is None or root is None:
        return None
    library = _library(root, name, cc, [source])
    if not library.exists():
        _build(source, library, cc)
    return library


def _library(root: Path, name: str, cc: list[str], parts: list[str]) -> Path:
    """Where the library of ``parts`` (what its source is a function of) is cached."""
    key = hashlib.sha256("\n".join([*cc, *FLAGS, platform.machine(), sys.platform, name,
                                    *parts]).encode()).hexdigest()
    return root / "compiled" / f"{name}_{key[:20]}.so"


def _build(source: str, library: Path, cc: list[str]) -> None:
    """Compile ``source`` into ``library`` atomically."""
    library.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=library.parent) as tmp:
        c_file = Path(tmp) / "functions.c"
        c_file.write_text(source)
        out = Path(tmp) / library.name
        result = subprocess.run([*cc, *FLAGS, str(c_file), "-o", str(out), "-lm"],
                                capture_output=True, text=True, check=False)
        if result.returncode != 0:
            raise RuntimeError(f"compiling with {' '.join(cc)} failed: "
                               f"{result.stderr[-500:].strip()}")
        os.replace(out, library)
