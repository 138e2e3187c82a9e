#!/usr/bin/env python
"""Speed of this checkout against another one (an earlier release), measured interleaved on the
same machine in the same run: ``bench.py`` of each checkout runs in turn, A B B A A B ..., so that a
drift of the machine's speed (other load, thermal state) falls on both alike. Prints, per timing
figure, the median over the rounds of each checkout and their ratio, and flags a figure more than
``--slower`` (10 %) slower; writes the figures as JSON (``--out``, atomically).

    python benchmarks/compare.py OTHER_CHECKOUT [--rounds 2] [--full] [--out PATH]

``make bench-compare BASE=<git ref>`` checks the ref out into a temporary folder and runs this.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]
# timing figures [ms, us or s; lower is better] and rates [per s; higher is better]
TIMES = ("median_ms", "median_us", "wall_s", "median_s", "step_us", "per_sample_us")
RATES = ("samples_per_s", "points_per_s")


def figures(doc, prefix: str = "") -> dict[str, float]:
    """The timing and rate figures of a bench.py JSON, by their path (a/b/c)."""
    out: dict[str, float] = {}
    if isinstance(doc, dict):
        for k, v in doc.items():
            if k in ("machine", "target_sets", "cpu_load"):
                continue
            out.update(figures(v, f"{prefix}/{k}" if prefix else str(k)))
    elif isinstance(doc, (int, float)) and not isinstance(doc, bool):
        leaf = prefix.rsplit("/", 1)[-1]
        if leaf.endswith(TIMES) or leaf.endswith(RATES):
            out[prefix] = float(doc)
    return out


def run_bench(checkout: Path, full: bool, out: Path) -> dict[str, float]:
    env = dict(os.environ, PYTHONPATH=str(checkout / "src"), MPLBACKEND="Agg")
    cmd = [sys.executable, str(checkout / "benchmarks" / "bench.py"), "--out", str(out)] + ([] if full else ["--quick"])
    subprocess.run(cmd, cwd=checkout, env=env, check=True, stdout=subprocess.DEVNULL)
    return figures(json.loads(out.read_text()))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("other", help="the checkout to compare against (its own src/ and benchmarks/)")
    ap.add_argument("--rounds", type=int, default=2, help="runs of each checkout (default 2)")
    ap.add_argument("--full", action="store_true", help="the full bench (default: bench.py --quick)")
    ap.add_argument("--slower", type=float, default=0.10, help="flag figures slower by more than this (0.10)")
    ap.add_argument("--out", default=str(HERE / "results" / "bench_compare.json"))
    args = ap.parse_args(argv)
    other = Path(args.other).resolve()
    runs: dict[str, list[dict[str, float]]] = {"other": [], "this": []}
    order = []
    for k in range(args.rounds):
        order += [("other", other), ("this", HERE)] if k % 2 == 0 else [("this", HERE), ("other", other)]
    with tempfile.TemporaryDirectory() as tmp:
        for j, (name, checkout) in enumerate(order):
            print(f"[{j + 1}/{len(order)}] bench.py of {name} ({checkout})", file=sys.stderr, flush=True)
            runs[name].append(run_bench(checkout, args.full, Path(tmp) / f"{j}.json"))
    keys = sorted(set.intersection(*(set(r) for r in runs["other"] + runs["this"])))
    table, slower = {}, []
    print(f"{'figure':70s} {'other':>12s} {'this':>12s} {'this/other':>10s}")
    for key in keys:
        a = statistics.median(r[key] for r in runs["other"])
        b = statistics.median(r[key] for r in runs["this"])
        rate = key.endswith(RATES)
        ratio = (a / b if rate else b / a) if a > 0 and b > 0 else float("nan")  # > 1: this is slower
        table[key] = {"other": a, "this": b, "slowdown": ratio, "rate": rate}
        flag = " SLOWER" if ratio > 1 + args.slower else ""
        if flag:
            slower.append(key)
        print(f"{key:70s} {a:12.5g} {b:12.5g} {ratio:10.3f}{flag}")
    print(f"{len(keys)} figures, {len(slower)} more than {args.slower:.0%} slower"
          + (": " + ", ".join(slower) if slower else ""))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp_out = out.with_suffix(".tmp")
    tmp_out.write_text(json.dumps({"other": str(other), "rounds": args.rounds, "full": args.full,
                                   "figures": table, "slower": slower}, indent=1) + "\n")
    os.replace(tmp_out, out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
