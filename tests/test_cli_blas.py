"""The console script runs NumPy's BLAS on one thread unless the user chose a count."""

import os
import subprocess
import sys

import pytest

from optgait.cli import BLAS_THREAD_VARIABLES, single_threaded_blas

# The console script's process, as `optgait problems` runs it (NumPy loaded by the command);
# at exit it prints the thread variables OpenBLAS read.
SCRIPT = """
import atexit, os, sys
from optgait.cli import entry
atexit.register(lambda: print(os.environ.get("OPENBLAS_NUM_THREADS"),
                              os.environ.get("OMP_NUM_THREADS")))
sys.argv = ["optgait", "problems"]
entry()
"""


def test_sets_one_thread_only_where_no_thread_variable_is_set() -> None:
    environ: dict[str, str] = {"PATH": "/bin"}
    assert single_threaded_blas(environ)
    assert environ == {"PATH": "/bin", "OPENBLAS_NUM_THREADS": "1"}
    for name in BLAS_THREAD_VARIABLES:
        chosen = {name: "4"}
        assert not single_threaded_blas(chosen)
        assert chosen == {name: "4"}


@pytest.mark.parametrize(("extra", "printed"), [({}, "1 None"), ({"OMP_NUM_THREADS": "3"},
                                                                  "None 3")])
def test_the_console_script_sets_it_before_numpy_loads(extra: dict[str, str],
                                                        printed: str) -> None:
    env = {k: v for k, v in os.environ.items() if k not in BLAS_THREAD_VARIABLES}
    out = subprocess.run([sys.executable, "-c", SCRIPT], env={**env, **extra},
                         capture_output=True, text=True, timeout=60, check=True)
    assert out.stdout.strip().splitlines()[-1] == printed
    # optgait.cli itself imports no NumPy, so the variable is read when NumPy loads
    probe = subprocess.run([sys.executable, "-c", "import sys, optgait.cli; "
                            "print('numpy' in sys.modules)"], env=env, capture_output=True,
                           text=True, timeout=60, check=True)
    assert probe.stdout.strip() == "False"
