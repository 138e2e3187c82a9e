"""ik/dk --plot FILE.png and --csv FILE: one solution at a glance, one row per cable."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from cdpm_nlp import load_scenario
from cdpm_nlp.cli.main import main

CSB = str(Path(__file__).resolve().parents[1] / "scenarios" / "csb.yaml")


def _rows(path: Path) -> list[list[str]]:
    return [line.split(",") for line in path.read_text().splitlines()]


def test_ik_writes_the_cable_table_and_the_figure(tmp_path, capsys):
    png, csv = tmp_path / "sol.png", tmp_path / "sol.csv"
    assert main(["ik", CSB, "--target", "0.9", "-1.3", "--plot", str(png), "--csv", str(csv), "--json",
                 "--quiet"]) == 0
    doc = json.loads(capsys.readouterr().out)
    rows = _rows(csv)
    assert rows[0][:3] == ["cable", "anchor_x_m", "anchor_y_m"] and all("_" in h or h in ("cable", "lambda")
                                                                        for h in rows[0])
    assert len(rows) == 1 + 4
    col = {h: k for k, h in enumerate(rows[0])}
    # the same columns as every kind's: the attachment (the point mass) and the cable's pull on it
    assert {"attachment_x_m", "attachment_y_m", "force_x_N", "force_y_N"} <= set(col)
    pull = np.zeros(2)
    for row, c in zip(rows[1:], doc["cables"]):
        assert float(row[col["L0_m"]]) == pytest.approx(c["L0"], rel=1e-15)
        assert float(row[col["lambda"]]) == pytest.approx(c["aspect_ratio"], rel=1e-15)
        np.testing.assert_allclose([float(row[col["attachment_x_m"]]), float(row[col["attachment_y_m"]])],
                                   doc["position"], rtol=0, atol=0)
        force = np.array([float(row[col["force_x_N"]]), float(row[col["force_y_N"]])])
        assert np.linalg.norm(force) == pytest.approx(c["tension_end"], rel=1e-12)  # the pull is the end tension
        pull += force
    robot = load_scenario(CSB).robot
    np.testing.assert_allclose(pull, [0.0, robot.weight], atol=1e-9 * robot.weight)  # they hold the weight
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_dk_writes_them_too(tmp_path):
    png, csv = tmp_path / "dk.png", tmp_path / "dk.csv"
    assert main(["dk", CSB, "--trial", "0.9", "-1.3", "--plot", str(png), "--csv", str(csv), "--quiet"]) == 0
    assert len(_rows(csv)) == 5 and png.stat().st_size > 1000


@pytest.mark.parametrize("flag, name", [("--plot", "sol.jpg"), ("--plot", "adir"), ("--csv", "adir")])
def test_bad_output_is_refused_before_solving(tmp_path, capsys, flag, name):
    (tmp_path / "adir").mkdir()
    before = sorted(p.name for p in tmp_path.iterdir())
    assert main(["ik", CSB, "--target", "0.9", "-1.3", flag, str(tmp_path / name), "--quiet"]) == 2
    assert capsys.readouterr().err.startswith(f"cdpm-nlp: error: {flag}")
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_no_file_for_an_unreachable_target(tmp_path):
    csv = tmp_path / "sol.csv"
    assert main(["ik", CSB, "--target", "-1", "-1", "--csv", str(csv), "--quiet"]) == 3
    assert not csv.exists()
