"""The benchmark script runs and writes its report (figures are measured there, never asserted)."""
import json
import subprocess
import sys

from .conftest import ROOT


def test_benchmark_quick_mode_writes_report(tmp_path):
    out = tmp_path / "bench.json"
    p = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench.py"), "--quick", "--out", str(out)],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    d = json.loads(out.read_text())
    for key in ("machine", "ik", "trajectory", "dk", "sweep", "baseline", "lower_bound", "targets"):
        assert key in d
    for study in ("csa", "csb"):
        for obj in ("sum", "max"):
            for mode in ("cold", "warm"):
                r = d["ik"][study][obj][mode]
                assert r["failed"] == 0 and r["median_ms"] > 0
            assert d["trajectory"][study][obj]["failed"] == 0
        for key in ("random_search_defaults", "random_search", "random_search_equal_time", "least_squares"):
            assert d["baseline"][study][key]["median_s"] > 0
    assert "Goals" in p.stdout
