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
