"""Rough edges of the command line and the scenario files (issue tracker items 1-4, 8-13), one
regression test each. Everything here is small: tiny grids, a few targets, in-process calls."""
import json
import os
import re
import shutil
import subprocess
import sys

import pytest

from cdpm_nlp import ScenarioError, load_scenario, parse_scenario
from cdpm_nlp.cli.main import build_parser

from .conftest import HANG_GUARD_S, ROOT, SCENARIOS, cli, one_line_error

CSA = str(SCENARIOS / "csa.yaml")
CSB = str(SCENARIOS / "csb.yaml")
CSA_TEXT = (SCENARIOS / "csa.yaml").read_text()
TINY_GRID = "workspace: {x: [0.5, 1.5, 2], y: [-1.6, -1.0, 2]}"


def without_reference(text: str) -> str:
    return text.split("\n# Published values")[0].split("\nreference:")[0] + "\n"


def with_grid(text: str, grid: str = TINY_GRID) -> str:
    return re.sub(r"^workspace:.*$", grid, text, flags=re.M)


def write(tmp_path, name, text) -> str:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return str(p)


# ---------------------------------------------------------------- 1. repeated --fix flags accumulate
def test_repeated_fix_flags_accumulate(capsys):
    code, out, err = cli(["ik", CSB, "--target", "0.25", "-0.975", "--fix", "3=1.0079", "--fix", "4=1.0071",
                          "--json"], capsys)
    assert code == 0, err
    d = json.loads(out)
    assert d["fixed"] == {"3": 1.0079, "4": 1.0071}  # cables by their number from 1
    lam = [c["aspect_ratio"] for c in d["cables"]]
    assert abs(lam[2] - 1.0079) < 1e-9 and abs(lam[3] - 1.0071) < 1e-9


def test_a_cable_fixed_in_two_flags_is_a_usage_error(capsys):
    code, out, err = cli(["ik", CSB, "--target", "0.25", "-0.975", "--fix", "3=1.0079", "--fix", "3=1.0071"], capsys)
    assert code == 2 and one_line_error(err) and "--fix: cable 3 given twice" in err and out == ""


# ---------------------------------------------------------------- 2. every scenario validate accepts runs
def readme_example() -> str:
    """The YAML example of README.md's 'Scenario files' section, with a tiny workspace grid."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("## Scenario files", 1)[1]
    block = section.split("```yaml\n", 1)[1].split("```", 1)[0]
    assert "fixed" in block
    block = "\n".join(line for line in block.splitlines() if not re.match(r"^reference:\s*\{\.\.\.\}", line))
    return with_grid(block + "\n")


@pytest.mark.parametrize("workspace", [False, True], ids=["no-workspace", "tiny-workspace"])
def test_run_the_readme_example(tmp_path, capsys, workspace):
    path = write(tmp_path, "example.yaml", readme_example())
    assert cli(["validate", path], capsys)[0] == 0
    out = tmp_path / "out"
    code, stdout, err = cli(["run", path, "--out", out, "--jobs", "1", "--quiet"]
                            + ([] if workspace else ["--no-workspace"]), capsys)
    # it runs to the end; with cable 3 prescribed, grid points near x = 2 can be `failed` (exit 1)
    assert code == 0 if not workspace else code in (0, 1), err
    assert "Traceback" not in err
    assert (out / "report.md").exists() and (out / "configurations.png").exists()
    assert (out / "workspace.csv").exists() == workspace
    records = json.loads((out / "run.json").read_text())["targets"]
    assert records[1]["fixed"] == {"3": 1.004}


@pytest.mark.parametrize("workspace", [False, True], ids=["no-workspace", "tiny-workspace"])
def test_run_a_scenario_without_targets(tmp_path, capsys, workspace):
    text = with_grid(without_reference(CSA_TEXT)).replace(
        "targets: [[0.0, -0.2], [0.3, -1.0], [0.5, -1.6], [1.0, -2.0]]\n", "")
    assert parse_scenario(text).targets == () and parse_scenario(text).reference is None
    path = write(tmp_path, "no_targets.yaml", text)
    assert cli(["validate", path], capsys)[0] == 0
    out = tmp_path / "out"
    code, _, err = cli(["run", path, "--out", out, "--jobs", "1", "--quiet"]
                       + ([] if workspace else ["--no-workspace"]), capsys)
    assert code == 0, err
    assert not (out / "configurations.png").exists()  # no configurations to draw
    assert "no `targets`" in (out / "report.md").read_text()
    assert (out / "workspace.csv").exists() == workspace


# ---------------------------------------------------------------- 3. validate checks the reference block
BAD_REFERENCES = [
    ("placeholder", "reference: {...}\n", "reference....", "unknown key"),
    ("x_D short", "reference: {x_D: [1.0]}\n", "reference.x_D", "one entry per target (4)"),
    ("Lambda row short", CSA_TEXT.split("reference:")[1].replace(
        "Lambda: [[0.999, 4.48, 3.91],", "Lambda: [[0.999, 4.48],"), "reference.Lambda.target 1",
     "must list 3 values"),
    ("Lambda a word", CSA_TEXT.split("reference:")[1].replace("[1.002, 0.999, 1.002]", "[1.002, 0.999, slack]"),
     "reference.Lambda.target 4.cable 3", "must be a number"),
    ("x_D a word", CSA_TEXT.split("reference:")[1].replace("x_D: [0.0172,", "x_D: [left,"),
     "reference.x_D.target 1", "must be a number"),
]


@pytest.mark.parametrize("case", BAD_REFERENCES, ids=[c[0] for c in BAD_REFERENCES])
def test_validate_rejects_the_reference_blocks_run_rejects(tmp_path, capsys, case):
    _, ref, field, reason = case
    body = ref if ref.startswith("reference:") else "reference:" + ref
    text = without_reference(CSA_TEXT) + body
    with pytest.raises(ScenarioError) as ei:
        parse_scenario(text)
    assert ei.value.field == field and reason in str(ei.value)
    path = write(tmp_path, "bad_ref.yaml", text)
    for command in (["validate", path], ["run", path, "--out", tmp_path / "out", "--no-workspace"]):
        code, out, err = cli(command, capsys)
        assert code == 2 and one_line_error(err) and f"{field}: " in err and reason in err, err
    assert not (tmp_path / "out").exists()


def test_reference_without_targets_is_refused():
    text = without_reference(CSA_TEXT).replace("targets: [[0.0, -0.2], [0.3, -1.0], [0.5, -1.6], [1.0, -2.0]]\n", "")
    with pytest.raises(ScenarioError) as ei:
        parse_scenario(text + "reference: {x_D: [], y_D: [], x_I: [], y_I: [], N: [], L: [], Lambda: []}\n")
    assert ei.value.field == "reference" and "no targets" in ei.value.reason


# ---------------------------------------------------------------- 4. at most n-2 prescribed cables
def test_more_fixes_than_n_minus_2_is_a_usage_error(capsys):
    code, out, err = cli(["ik", CSA, "--target", "0.5", "-1.0", "--fix", "1=1.01", "--fix", "2=1.02"], capsys)
    assert code == 2 and one_line_error(err) and out == ""
    assert "--fix: at most n - DOF = 1 of the 3 cables can be prescribed" in err


def test_more_fixes_than_n_minus_2_in_the_scenario():
    with pytest.raises(ScenarioError) as ei:
        parse_scenario(CSA_TEXT.replace("objective: sum}", "objective: sum, fixed: {1: 1.01, 3: 1.02}}"))
    assert ei.value.field == "inverse.fixed" and "at most n - DOF = 1 cables" in ei.value.reason


# ---------------------------------------------------------------- 8. grids and --out checked before the sweep
def test_zero_width_grid_axis_is_refused(tmp_path, capsys):
    out = tmp_path / "out"
    code, _, err = cli(["workspace", CSA, "--grid", "0", "0", "5", "-2", "-0.2", "5", "--out", out], capsys)
    assert code == 2 and one_line_error(err) and "--grid: workspace.x: start = stop = 0 has zero width" in err
    assert not out.exists()


def test_single_point_grid_axis_reports_no_area_not_nan(tmp_path, capsys):
    out = tmp_path / "out"
    code, stdout, err = cli(["workspace", CSA, "--grid", "1", "1", "1", "-1.5", "-1.0", "2", "--jobs", "1",
                             "--out", out], capsys)
    assert code == 0, err
    assert "nan" not in stdout.lower() and "no reachable area" in stdout
    assert "nan" not in (out / "report.md").read_text().lower()
    assert json.loads((out / "workspace.json").read_text())["boundary"]["fraction"] is None


@pytest.mark.parametrize("command", ["workspace", "run"])
@pytest.mark.parametrize("where", ["existing file", "below a file"])
def test_bad_out_fails_before_solving_and_writes_nothing(tmp_path, capsys, monkeypatch, command, where):
    import cdpm_nlp.reports.run
    import cdpm_nlp.workspace.grid_sweep

    def no_solving(*a, **k):
        raise AssertionError("solved before checking --out")

    monkeypatch.setattr(cdpm_nlp.workspace.grid_sweep, "sweep", no_solving)
    monkeypatch.setattr(cdpm_nlp.reports.run, "run_scenario", no_solving)
    blocker = tmp_path / "README.md"
    blocker.write_text("keep me\n")
    out = blocker if where == "existing file" else blocker / "sub"
    extra = ["--grid", "0.5", "1.5", "2", "-1.6", "-1.0", "2"] if command == "workspace" else []
    code, _, err = cli([command, CSA, "--out", out, *extra], capsys)
    assert code == 2 and one_line_error(err) and "--out: " in err and "not a folder" in err
    assert blocker.read_text() == "keep me\n" and sorted(p.name for p in tmp_path.iterdir()) == ["README.md"]


# ---------------------------------------------------------------- 9. workspace writes to a folder of its own
def test_workspace_never_overwrites_a_reproduction(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    repro = tmp_path / "results" / "csa"
    repro.mkdir(parents=True)
    (repro / "report.md").write_text("the paper reproduction\n")
    (repro / "run.json").write_text("{}\n")
    grid = ["--grid", "0.5", "1.5", "2", "-1.6", "-1.0", "2", "--jobs", "1", "--quiet"]
    code, _, err = cli(["workspace", CSA, *grid], capsys)
    assert code == 0, err
    assert (tmp_path / "results" / "csa-workspace" / "report.md").exists()
    assert (repro / "report.md").read_text() == "the paper reproduction\n"
    assert sorted(p.name for p in repro.iterdir()) == ["report.md", "run.json"]
    code, _, err = cli(["workspace", CSA, *grid, "--out", repro], capsys)  # nor when asked to
    assert code == 2 and one_line_error(err) and "run.json" in err
    assert (repro / "report.md").read_text() == "the paper reproduction\n"
    assert "-workspace/" in subcommands()["workspace"].format_help()


# ---------------------------------------------------------------- 11. reruns reproduce the report files
def test_rerun_gives_byte_identical_report_files(tmp_path, capsys):
    path = write(tmp_path, "csa_small.yaml", with_grid(CSA_TEXT))
    for name in ("a", "b"):
        code, _, err = cli(["run", path, "--out", tmp_path / name, "--jobs", "1", "--quiet"], capsys)
        assert code == 0, err
    files = sorted(p.name for p in (tmp_path / "a").iterdir())
    assert files == sorted(p.name for p in (tmp_path / "b").iterdir())
    assert {"report.md", "run.json", "workspace.json", "timings.json", "configurations.png"} <= set(files)
    for name in files:
        if name != "timings.json":
            assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name
    assert "wall time" not in (tmp_path / "a" / "report.md").read_text()
    assert "solve_time" not in (tmp_path / "a" / "run.json").read_text()
    timings = json.loads((tmp_path / "a" / "timings.json").read_text())
    assert timings["wall_s"] > 0 and "workspace" in timings and "host" in timings["environment"]


@pytest.mark.skipif(shutil.which("git") is None or not (ROOT / ".git").exists(), reason="needs the git checkout")
def test_gitignore_keeps_run_varying_files_out_and_benchmarks_in():
    def ignored(path: str) -> bool:
        return subprocess.run(["git", "check-ignore", "-q", "--no-index", path], cwd=ROOT).returncode == 0

    assert ignored("results/csa/timings.json") and ignored("results/csa-workspace/report.md")
    assert not ignored("results/benchmarks.json") and not ignored("results/csa/report.md")


# ---------------------------------------------------------------- 12. progress lines, --quiet, --help
def test_progress_lines_on_stderr_and_quiet_silences_them(tmp_path, capsys):
    grid = ["--grid", "0.5", "1.5", "2", "-1.6", "-1.0", "2", "--jobs", "1"]
    code, out, err = cli(["workspace", CSA, *grid, "--out", tmp_path / "a"], capsys)
    assert code == 0 and "writing report" in err and "writing report" not in out
    code, out, err = cli(["workspace", CSA, *grid, "--out", tmp_path / "b", "--quiet"], capsys)
    assert code == 0 and err == "" and out == ""


def test_first_compilation_is_announced(tmp_path):
    """A cold cache (a compiler that fails at once, so that the test stays fast): one line before
    the first build, none with --quiet; the command still works (uncompiled functions)."""
    cc = tmp_path / "fake-cc"
    cc.write_text("#!/bin/sh\nexit 1\n")
    cc.chmod(0o755)
    env = dict(os.environ, CDPM_NLP_CACHE=str(tmp_path / "cache"), CDPM_NLP_CC=str(cc), CDPM_NLP_JIT="1")
    for quiet in (False, True):
        cmd = [sys.executable, "-m", "cdpm_nlp.cli", "dk", CSA, "--trial", "0.3", "-1.0"] + (["--quiet"] if quiet else [])
        p = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=HANG_GUARD_S)
        assert p.returncode == 0, p.stderr
        assert p.stderr.count("compiling solver functions (first use") == (0 if quiet else 1), p.stderr


def subcommands() -> dict:
    return next(a for a in build_parser()._actions if a.choices and "run" in a.choices).choices


def test_help_describes_every_argument_with_exit_codes_and_examples():
    for name, p in subcommands().items():
        for action in p._actions:
            assert action.help, (name, action.dest)
        text = p.format_help()
        assert "exit codes:" in text and "130" in text and f"cdpm-nlp {name} " in text.split("examples:")[1], name


# ---------------------------------------------------------------- 13 and 10. messages; cables numbered from 1
def test_a_directory_is_not_a_scenario(tmp_path, capsys):
    code, _, err = cli(["validate", tmp_path], capsys)
    assert code == 2 and one_line_error(err) and "is a directory" in err and "no such file" not in err


def test_a_non_yaml_file_is_named(tmp_path, capsys):
    for name, text in (("notes.md", "# Title\n\nkey: value: more\n"), ("script.py", "import os\nprint(os)\n")):
        path = write(tmp_path, name, text)
        code, _, err = cli(["validate", path], capsys)
        assert code == 2 and one_line_error(err) and err.startswith(f"cdpm-nlp: error: {path}: "), err


def test_anchor_of_three_numbers_says_how_many():
    with pytest.raises(ScenarioError) as ei:
        parse_scenario(CSA_TEXT.replace("{anchor: [1.0, 0.0]}", "{anchor: [1.0, 0.0, 0.5]}"))
    assert str(ei.value).startswith("cable 2.anchor: has 3 coordinates, but the robot is taken as planar")


def test_scenario_errors_number_cables_from_1():
    with pytest.raises(ScenarioError) as ei:
        parse_scenario(CSA_TEXT.replace("{anchor: [0.0, 0.0]}", "{anchor: [0.0, 0.0], EA: -1}"))
    assert ei.value.field == "cable 1.EA"
    with pytest.raises(ScenarioError) as ei:
        parse_scenario(CSA_TEXT.replace("[2.0, 0.0]", "[1.0, 0.0]"))
    assert str(ei.value) == "cable 3.anchor: coincides with the anchor of cable 2"
    # inverse.fixed keeps the file's cable numbers (the API's convention, as the CLI's --fix)
    sc = parse_scenario(CSA_TEXT.replace("objective: sum}", "objective: sum, fixed: {3: 1.004}}"))
    assert sc.inverse.fixed == ((3, 1.004),)
    assert load_scenario(CSA).inverse.fixed == ()
