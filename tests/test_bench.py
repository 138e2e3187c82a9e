"""The benchmark script runs and writes its report (figures are measured there, never asserted)."""
import json
import subprocess
import sys

from .conftest import HANG_GUARD_S, ROOT


def test_benchmark_quick_mode_writes_report(tmp_path):
    out = tmp_path / "bench.json"
    p = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench.py"), "--quick", "--out", str(out)],
                       capture_output=True, text=True, timeout=HANG_GUARD_S)
    assert p.returncode == 0, p.stderr[-2000:]
    d = json.loads(out.read_text())
    for key in ("machine", "ik", "trajectory", "dk", "sweep", "end_to_end", "baseline", "lower_bound", "targets"):
        assert key in d
    for study in ("csa", "csb"):
        for obj in ("sum", "max"):
            for mode in ("cold", "warm"):
                r = d["ik"][study][obj][mode]
                assert r["failed"] == 0 and r["median_ms"] > 0
            assert d["trajectory"][study][obj]["failed"] == 0
        for key in ("random_search_defaults", "random_search", "random_search_equal_time", "least_squares"):
            assert d["baseline"][study][key]["median_s"] > 0
    # the workspace command end to end, beside its sweep, and its figures alone
    (sweep_key,) = d["sweep"]
    e2e = d["end_to_end"][sweep_key]
    assert e2e["command"]["runs"] == len(e2e["command"]["wall_s"]) >= 1
    assert 0 < e2e["command"]["best_s"] <= e2e["command"]["median_s"]
    assert all(v is None or 0 < v < w for v, w in zip(e2e["command"]["sweep_wall_s"], e2e["command"]["wall_s"]))
    f = e2e["figures"]
    assert f["total_median_s"] > 0 and set(f["per_figure_median_s"]) == set(f["png_bytes"])
    assert "Goals" in p.stdout and "end to end" in p.stdout
