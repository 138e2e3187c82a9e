import os
from pathlib import Path

import pytest

import cdpm_nlp
from cdpm_nlp import load_scenario


def _import_all() -> None:
    """Import every module of the package before any test runs. Hypothesis draws some examples
    from the literal constants of the loaded local modules, so without this the examples of a
    property test depend on which lazily imported modules earlier tests happened to load (a test
    could pass alone and fail in the suite). With it they depend only on the code itself."""
    import importlib
    import pkgutil

    for mod in pkgutil.walk_packages(cdpm_nlp.__path__, "cdpm_nlp."):
        importlib.import_module(mod.name)


_import_all()

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
# How long a test waits for a subprocess or a condition before it calls it hung (a guard against a
# test that never ends, not a speed requirement: CI machines are shared and busy; speed is measured by
# `make bench`, and no test asserts a wall time)
HANG_GUARD_S = 900.0


def live_processes(field: int, value: int) -> list[int]:
    """Pids of the live (not zombie) processes whose /proc stat field ``field`` (after the command
    name: 0 state, 1 parent pid, 2 process group) is ``value`` (Linux)."""
    found = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as fh:
                    fields = fh.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if fields[0] != "Z" and int(fields[field]) == value:
                found.append(int(d))
    return found


def wait_until(condition, poll_s: float = 0.1) -> bool:
    """Poll ``condition()`` until it is true (True) or HANG_GUARD_S has passed (False)."""
    import time

    deadline = time.monotonic() + HANG_GUARD_S
    while not condition():
        if time.monotonic() > deadline:
            return False
        time.sleep(poll_s)
    return True

try:  # property-test profiles: CI default, `make test-long` ten times more examples
    from hypothesis import HealthCheck, settings

    # derandomized: the same examples on every run, so CI is reproducible (pinned known failures
    # stay failures); the long profile explores ten times more
    settings.register_profile("ci", max_examples=40, deadline=None, derandomize=True, database=None,
                              suppress_health_check=[HealthCheck.too_slow])
    settings.register_profile("long", max_examples=400, deadline=None, derandomize=True, database=None,
                              suppress_health_check=[HealthCheck.too_slow])
    settings.load_profile(os.environ.get("CDPM_HYPOTHESIS_PROFILE", "ci"))
except ImportError:  # pragma: no cover
    pass


def cli(args, capsys):
    """Run the CLI in this process: (exit code, stdout, stderr)."""
    from cdpm_nlp.cli.main import main

    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def one_line_error(err: str) -> bool:
    """The CLI's contract for bad input: one line ``cdpm-nlp: error: ...``, no traceback."""
    return err.count("\n") == 1 and err.startswith("cdpm-nlp: error: ") and "Traceback" not in err


@pytest.fixture(scope="session")
def csa():
    return load_scenario(SCENARIOS / "csa.yaml")


@pytest.fixture(scope="session")
def csb():
    return load_scenario(SCENARIOS / "csb.yaml")


@pytest.fixture(scope="session", autouse=True)
def _compiled_functions():
    """Compile (or load from the cache) the C functions for the shipped robots' cable counts once,
    before tests start subprocesses that would otherwise all build them on first use."""
    from cdpm_nlp import InverseSolver

    for name in ("csa", "csb"):
        InverseSolver(load_scenario(SCENARIOS / f"{name}.yaml").robot)
