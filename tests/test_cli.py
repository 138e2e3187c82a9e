import json
import subprocess
import sys

import pytest

from cdpm_nlp.cli.main import main

from .conftest import SCENARIOS

CSA = str(SCENARIOS / "csa.yaml")


def run(args, capsys):
    code = main(args)
    out, err = capsys.readouterr()
    return code, out, err


def test_dk_json_contract(capsys):
    code, out, _ = run(["dk", CSA, "--trial", "0.3", "-1.0", "--json"], capsys)
    assert code == 0
    d = json.loads(out)
    assert d["status"] == "solved" and d["stable"] is True
    assert set(d["robot"]) >= {"gravity", "end_effector_mass", "cables"}
    assert len(d["cables"]) == 3
    for c in d["cables"]:
        assert set(c) >= {"H", "V", "L0", "length", "tension_end", "tension_anchor"}
    assert d["verification"]["max_position_error"] < 1e-12


def test_ik_json_and_exit_codes(capsys):
    code, out, _ = run(["ik", CSA, "--target", "0.3", "-1.0", "--json"], capsys)
    d = json.loads(out)
    assert code == 0 and d["status"] == "reached"
    assert d["target"] == [0.3, -1.0] and d["objective"] == "sum" and d["lambda_max"] == 1.1
    assert all("aspect_ratio" in c for c in d["cables"])
    code, out, _ = run(["ik", CSA, "--target", "0", "-0.2", "--json"], capsys)
    d = json.loads(out)
    assert code == 3 and d["status"] == "unreachable" and d["required_lambda"] is None


@pytest.mark.parametrize("args", [
    ["ik", CSA, "--target", "x", "1"],
    ["ik", CSA, "--target", "0.3", "-1", "--objective", "median"],
    ["ik", CSA, "--target", "0.3", "-1", "--fix", "7=1.0"],
    ["ik", CSA, "--target", "0.3", "-1", "--lambda-max", "-2"],
    ["dk", CSA, "--lengths", "1", "2"],
    ["dk", CSA, "--lengths", "1", "2", "nan"],
    ["dk", "missing.yaml", "--trial", "0", "-1"],
    ["bogus"],
])
def test_bad_input_is_one_line_exit_2(args, capsys):
    code, out, err = run(args, capsys)
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("cdpm-nlp: error:")
    assert "Traceback" not in err


def test_console_script_entry_point():
    p = subprocess.run([sys.executable, "-m", "cdpm_nlp.cli", "validate", CSA], capture_output=True, text=True)
    assert p.returncode == 0 and "ok" in p.stdout
