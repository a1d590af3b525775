"""relax tells scripts the truth: 1 when not converged, 130 when interrupted (issue 10)."""
from __future__ import annotations

import json
import signal
import subprocess
import sys
from pathlib import Path


def test_not_converged_exits_1_and_the_report_says_so(run):
    res = run("relax", "--quality", "draft", "--max-iter", 1, "--report", "--out", "s.ply",
              "cone", "--lambda", 0.8, "--size", 20)
    assert res.exit_code == 1  # was 0
    assert res.stderr.strip().splitlines()[-1].startswith("maskgen: not converged (max_iter")
    assert "wrote s.ply" in res.stdout and Path("s.ply").stat().st_size > 0
    report = json.loads(Path("s.json").read_text())
    assert report["converged"] is False and report["status"] == "max_iter"


def test_ctrl_c_exits_130_with_complete_listed_files(tmp_path):
    proc = subprocess.Popen(
        [sys.executable, "-m", "maskgen", "relax", "--quality", "draft", "--tol", "1e-12",
         "--report", "--out", "s.ply", "anticone", "--lambda", "0.8", "--size", "20"],
        cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    err_lines = []
    for line in proc.stderr:  # 75 Newton iterations to go: interrupt after the second
        err_lines.append(line)
        if "iteration 2:" in line:
            proc.send_signal(signal.SIGINT)
            break
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err  # was 0
    assert err.strip().splitlines()[-1].startswith("maskgen: interrupted after")
    written = [line.split()[1] for line in out.splitlines() if line.startswith("wrote ")]
    assert written == ["s.ply", "s.json"]
    assert json.loads((tmp_path / "s.json").read_text())["status"] == "interrupted"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.json", "s.ply"]
    assert "Traceback" not in err
