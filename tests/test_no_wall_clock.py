"""No test asserts a wall-clock time: CI machines are shared and busy, and speed belongs to
``make bench`` (benchmarks/), which prints figures. A test may read a clock only to stop waiting for
something that hangs (``conftest.wait_until``, ``conftest.HANG_GUARD_S``) or to pace itself."""
from __future__ import annotations

import re
from pathlib import Path

TESTS = Path(__file__).resolve().parent
# the clocks one times code with (a monotonic clock may pace a test: spread signals over a run)
CLOCKS = re.compile(r"\b(?:perf_counter|process_time|thread_time)(?:_ns)?\s*\(|\btime\.time\s*\(|\bassert\b.*\bmonotonic\s*\(")


def test_no_test_times_code():
    offending = []
    for path in sorted(TESTS.rglob("*.py")):
        if path.name in (Path(__file__).name, "conftest.py"):  # conftest.wait_until holds the one guard
            continue
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if CLOCKS.search(line) :
                offending.append(f"{path.relative_to(TESTS)}:{number}: {line.strip()}")
    assert not offending, "clock reads in tests (assert work, not time):\n" + "\n".join(offending)


def test_subprocess_timeouts_are_the_hang_guard():
    offending = [f"{p.relative_to(TESTS)}:{n}: {line.strip()}" for p in sorted(TESTS.rglob("*.py"))
                 for n, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1)
                 if re.search(r"timeout\s*=\s*[0-9]", line)]
    assert not offending, "numeric timeouts (use conftest.HANG_GUARD_S):\n" + "\n".join(offending)
