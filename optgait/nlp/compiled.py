"""C compiled to a shared library once per machine, kept in a disk cache.

Two users: CasADi functions (:func:`compile_library`) and optgait's own C kernels
(:func:`compile_source`, the banded LDL^T of :mod:`optgait.nlp.kernels`).

CasADi's own ``jit`` compiles at every solver creation. The per-node functions of the
``banded`` backend are small and the same for every problem of one structure, so here the
serialised functions are hashed and the library is built once under
``$OPTGAIT_CACHE_DIR`` (default ``~/.cache/optgait``), then loaded with ``casadi.external``
by every later process. The library is written to a temporary name and renamed into
place, so concurrent processes (sweep workers) never load a half-written file.

Without a C compiler (``cc``, or ``$CC``), without a writable cache directory, or when
compiling or loading fails, the functions stay interpreted by CasADi's virtual machine;
:func:`compile_library` then returns them unchanged, says so with a warning (no compiler
or no cache directory: silently) and returns no library.
"""

from __future__ import annotations

import ctypes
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
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

FLAGS = ("-O3", "-ffp-contract=off", "-fno-math-errno", "-fPIC", "-shared", "-w")
"""Compiler flags: -O3 compiles a node function in about a second and runs it several times
faster than CasADi's virtual machine (``benchmarks/nlp_scaling.py``); against -O2 it
vectorises the kernels' loops over independent entries (``J y`` 2-3 times faster), with
the same results to the bit (no reassociation without -ffast-math). -ffp-contract=off keeps
``a * b + c`` two roundings where the target has fused multiply-adds (aarch64), as NumPy's
separate passes round it; no -march=native, whose FMA changed the node functions' values
and whose library another machine sharing the cache could not run."""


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


def compile_library(functions: list[ca.Function],
                    name: str) -> tuple[list[ca.Function], Path | None]:
    """``functions`` loaded from a compiled library, and that library (None: not compiled).

    The library is built now unless cached. Without a C compiler, without a writable cache,
    or when compiling or loading fails, the functions are returned as they are, with None,
    and a warning says why.
    """
    try:
        library = function_library(functions, name)
        if library is None:
            return functions, None
        return load_functions(library, [fun.name() for fun in functions]), library
    except (OSError, RuntimeError) as exc:
        warnings.warn(f"optgait: the node functions run interpreted ({exc})", stacklevel=2)
        return functions, None


def load_functions(library: Path, names: list[str]) -> list[ca.Function]:
    """The functions ``names`` of a library :func:`function_library` built.

    Raises ``RuntimeError`` (CasADi's) when the library or a function does not load.
    """
    return [ca.external(name, str(library)) for name in names]


class NodeLoop:
    """A compiled function evaluated at many nodes by one C loop over them.

    CasADi's ``Function.map`` of an external function spends about 200 ns per node calling
    it (on the seed 002 walk's node functions, as long as the values themselves); the loop
    in the library (:func:`library_loops`) calls the generated C function directly.
    """

    def __init__(self, function: ca.Function, call: Any) -> None:
        self.function = function
        """The function (its inputs' and outputs' sizes)."""
        self._call = call

    def bind(self, inputs: list[NDArray[np.float64]], outputs: list[NDArray[np.float64]],
             n: int) -> BoundLoop:
        """A call that evaluates nodes ``0 .. n - 1`` from ``inputs`` into ``outputs``.

        Input i of node k is row k of ``inputs[i]`` (C-contiguous float64 (rows, size_i),
        ``rows >= n``), or the whole of a 1-D array (size_i,) for every node; output j of node
        k is written into row k of ``outputs[j]`` (rows >= n). The arrays are read and written
        in place at every call (the bound call keeps them alive).
        """
        fun = self.function
        if len(inputs) != fun.n_in() or len(outputs) != fun.n_out():
            raise ValueError(f"{fun.name()}: {fun.n_in()} inputs and {fun.n_out()} outputs "
                             f"are needed, not {len(inputs)} and {len(outputs)}")
        arg_steps = [_loop_step(a, fun.nnz_in(i), n, f"{fun.name()} input {i}", False)
                     for i, a in enumerate(inputs)]
        res_steps = [_loop_step(a, fun.nnz_out(j), n, f"{fun.name()} output {j}", True)
                     for j, a in enumerate(outputs)]
        return BoundLoop(self._call, fun.name(), n, inputs, outputs, arg_steps, res_steps)


class BoundLoop:
    """A :class:`NodeLoop` bound to its arrays (:meth:`NodeLoop.bind`): call it to evaluate."""

    def __init__(self, call: Any, name: str, n: int, inputs: list[NDArray[np.float64]],
                 outputs: list[NDArray[np.float64]], arg_steps: list[int],
                 res_steps: list[int]) -> None:
        self._call, self.name = call, name
        self.arrays = (inputs, outputs)
        """The arrays the pointers below point into, kept alive."""
        self._args = (ctypes.c_longlong(n),
                      (ctypes.c_void_p * len(inputs))(*[a.ctypes.data for a in inputs]),
                      (ctypes.c_longlong * len(inputs))(*arg_steps),
                      (ctypes.c_void_p * len(outputs))(*[a.ctypes.data for a in outputs]),
                      (ctypes.c_longlong * len(outputs))(*res_steps))

    def __call__(self) -> None:
        """Evaluate the nodes (the outputs are overwritten)."""
        status = self._call(*self._args)
        if status != 0:  # pragma: no cover - generated SX code returns 0; malloc of < 2 kB
            raise RuntimeError(f"{self.name}: the compiled function failed"
                               f"{' (no memory)' if status == 2 else ''}")


def _loop_step(array: NDArray[np.float64], size: int, n: int, what: str,
               writeable: bool) -> int:
    """Entries between two nodes' rows of ``array`` (0: one row for every node)."""
    if (array.dtype != np.float64 or not array.flags.c_contiguous
            or (writeable and not array.flags.writeable)):
        raise ValueError(f"{what}: a C-contiguous{' writeable' if writeable else ''} float64 "
                         f"array is needed")
    if array.ndim == 1 and array.shape == (size,) and not writeable:
        return 0
    if array.ndim != 2 or array.shape[1] != size or array.shape[0] < n:
        raise ValueError(f"{what}: shape (>= {n}, {size}) is needed, not {array.shape}")
    return size


def library_loops(library: Path, functions: list[ca.Function]) -> list[NodeLoop] | None:
    """The node loops of ``functions`` in ``library`` (:func:`function_library`).

    ``functions`` give the loops' sizes (the symbolic functions or those loaded from the
    library); None when the library or a loop does not load.
    """
    try:
        lib = ctypes.CDLL(str(library))
        loops = []
        for fun in functions:
            call = getattr(lib, f"{fun.name()}_loop")
            call.restype = ctypes.c_int
            call.argtypes = [ctypes.c_longlong, ctypes.c_void_p, ctypes.c_void_p,
                             ctypes.c_void_p, ctypes.c_void_p]
            loops.append(NodeLoop(fun, call))
        return loops
    except (OSError, AttributeError):
        return None


def _loop_source(fun: ca.Function) -> str:
    """C: ``<name>_loop``, the generated ``<name>`` called at n nodes with strided arrays.

    Its work arrays come from the heap, once per call (a large function's would not fit on
    a thread's stack); it returns 0, 1 where the function failed, 2 without memory.
    """
    name = fun.name()
    return f"""
#include <stdlib.h>
int {name}_loop(long long n, const casadi_real** arg, const long long* arg_step,
                casadi_real** res, const long long* res_step) {{
  const casadi_real* a[{max(fun.sz_arg(), 1)}];
  casadi_real* r[{max(fun.sz_res(), 1)}];
  casadi_int* iw = (casadi_int*) malloc(sizeof(casadi_int) * {fun.sz_iw() + 1});
  casadi_real* w = (casadi_real*) malloc(sizeof(casadi_real) * {fun.sz_w() + 1});
  int status = 0;
  if (!iw || !w) status = 2;
  for (long long k = 0; k < n && !status; ++k) {{
    for (int i = 0; i < {fun.n_in()}; ++i) a[i] = arg[i] + k * arg_step[i];
    for (int i = 0; i < {fun.n_out()}; ++i) r[i] = res[i] + k * res_step[i];
    if ({name}(a, r, iw, w, 0)) status = 1;
  }}
  free(iw);
  free(w);
  return status;
}}
"""


def function_library(functions: list[ca.Function], name: str) -> Path | None:
    """The library of ``functions`` and their node loops, built now unless cached.

    None without a compiler or a writable cache; a failed build raises.
    """
    cc = compiler()
    root = cache_dir()
    if cc is None or root is None:
        return None
    # The generated source is a function of the serialised functions and CasADi's version:
    # hashing those is four times faster than generating the source (7 ms for the banded
    # backend's functions), which only a build needs.
    loops = "".join(_loop_source(fun) for fun in functions)
    library = _library(root, name, cc, [ca.CasadiMeta.version(), repr(sorted(CODEGEN.items())),
                                        loops, *(f.serialize() for f in functions)])
    if not library.exists():
        generator = ca.CodeGenerator(name, CODEGEN)
        for fun in functions:
            generator.add(fun)
        _build(generator.dump() + loops, library, cc)
    return library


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
