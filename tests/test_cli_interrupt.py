"""Ctrl-C during a solve writes nothing and leaves an existing result alone."""

import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_interrupt_keeps_previous_results(tmp_path: Path) -> None:
    out = tmp_path / "result"
    out.mkdir()
    marker = out / "report.json"
    marker.write_text("previous result\n")
    # A fine grid keeps Ipopt busy for well over the 4 s before the interrupt.
    proc = subprocess.Popen(
        [sys.executable, "-m", "optgait.cli", "solve",
         str(ROOT / "problems" / "seed002_biped14_walk.toml"), "--set", "discretisation.dt=0.002",
         "--set", "solver.name=ipopt",
         "--out", str(out), "--force", "--no-figures"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(4.0)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "nothing was written" in err
    assert "Traceback" not in err
    assert marker.read_text() == "previous result\n"
    assert sorted(p.name for p in out.iterdir()) == ["report.json"]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".result.")]


IPOPT_INTERRUPTED = """
import os, signal, sys, threading, time
from optgait.nlp import ipopt
from optgait.nlp.build import build_nlp
from optgait.nlp.result import SolverCache
from optgait.problem import load_problem

problem = load_problem(sys.argv[1], {"discretisation.dt": 0.02, "solver.name": "ipopt"})
nlp, cache = build_nlp(problem), SolverCache()
ipopt.solver_for(nlp, cache)  # made before the clock: the interrupt lands in the solve
threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT)).start()
start = time.perf_counter()
try:
    result = ipopt.solve(nlp, cache)
    print("returned", result.return_status, result.iterations)
except KeyboardInterrupt:
    print("interrupted", time.perf_counter() - start)
print("handler restored", signal.getsignal(signal.SIGINT) is signal.default_int_handler)
"""


def test_ctrl_c_stops_an_ipopt_solve_and_raises() -> None:
    """Ctrl-C half a second into Ipopt's solve of the seed 002 walk at 20 ms (which runs
    into Ipopt's 300-iteration limit, half a minute, when left alone): the solve stops and
    ``KeyboardInterrupt`` is raised, not a failed solve returned, and Python's own handler
    is back afterwards."""
    proc = subprocess.run([sys.executable, "-c", IPOPT_INTERRUPTED,
                           str(ROOT / "problems" / "seed002_biped14_walk.toml")],
                          capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr
    first, second = proc.stdout.strip().splitlines()
    assert first.startswith("interrupted "), first
    assert float(first.split()[1]) < 10.0
    assert second == "handler restored True"
