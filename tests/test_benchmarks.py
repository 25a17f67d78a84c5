"""The benchmark scripts run in smoke mode (coarse grids, seconds) as part of the suite."""

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_nlp_scaling_smoke(tmp_path: Path) -> None:
    out = tmp_path / "scaling.json"
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "nlp_scaling.py"), "--smoke",
                           "--out", str(out)], capture_output=True, text=True, timeout=300,
                          check=False)
    assert proc.returncode == 0, proc.stderr
    data = json.loads(out.read_text())
    rows = data["rows"]
    assert {r["assembled_derivatives"] for r in rows} == {True, False}
    assert all(r["status"] == "Solve_Succeeded" for r in rows)
    # Both derivative paths solve the same NLP: same iteration counts on the same grid.
    for dt in {r["dt_s"] for r in rows}:
        its = {r["iterations"] for r in rows if r["dt_s"] == dt}
        assert len(its) == 1, f"dt={dt}: iterations differ between derivative paths: {its}"
    assert "nodes" in proc.stdout
