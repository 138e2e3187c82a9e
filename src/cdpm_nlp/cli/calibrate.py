"""The command ``calibrate``: identify a robot's parameters from measured poses (exit codes as in
``cli.main``)."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from cdpm_nlp.cli.args import EXIT_FAILED, EXIT_OK
from cdpm_nlp.cli.common import _slug
from cdpm_nlp.errors import UsageError
from cdpm_nlp.io import folder_problem, retire, to_json


def cmd_calibrate(args) -> int:
    from cdpm_nlp.calibrate import calibrate, read_measurements
    from cdpm_nlp.calibrate.parameters import ParameterSet, parse_groups
    from cdpm_nlp.model.scenario import load_scenario
    from cdpm_nlp.reports.calibration import FILES, write_calibration

    sc = load_scenario(args.scenario)
    r = sc.robot
    groups = parse_groups(args.estimate, r)
    ParameterSet(r, groups)  # a bad --estimate fails before the measurements are read
    meas = read_measurements(args.measurements, r)
    out = Path(args.out) if args.out else Path("results") / f"{_slug(sc.name)}-calibration"
    problem = folder_problem(out, FILES)
    if problem:
        raise UsageError(f"--out: {problem}")
    if not args.quiet:
        print(f"calibrating {sc.name}: {meas.count} poses, estimating {', '.join(groups)} ...", file=sys.stderr)
    res = calibrate(sc, meas, groups, sigma_position=args.sigma_position, sigma_angle_deg=args.sigma_angle,
                    sigma_tension=args.sigma_tension, robust=not args.no_robust, suggest=args.suggest_poses or 0)
    if not np.isfinite(res.verification_error):  # nothing is reported that the independent check rejects
        print(f"{sc.name}: FAILED: a pose's equilibrium in the calibrated robot did not pass the independent "
              "check (statics.verify); nothing written", file=sys.stderr)
        return EXIT_FAILED
    retire(out, FILES)
    write_calibration(out, args.scenario, res, sc.name)
    if args.json:
        print(to_json({"scenario": sc.name, "out": str(out), **res.to_dict()}))
        return EXIT_OK
    st = res.stats
    keep = res.weights > 0
    print(f"{sc.name}: calibrated from {meas.count} poses ({len(res.rejected_rows)} given weight 0"
          f"{': rows ' + ', '.join(map(str, res.rejected_rows)) if res.rejected_rows else ''}); "
          f"position residual {np.max(res.residuals.position_before) * 1e3:.3f} mm -> "
          f"{np.max(res.residuals.position_after[keep]) * 1e3:.3f} mm (largest), noise scale {st.scale:.3g}, "
          f"rank {st.rank} of {len(res.names)}, condition number {st.condition:.3g}, {res.time_s:.2f} s")
    for name, unit, a, b, s in zip(res.names, res.units, res.nominal, res.estimate, st.se):
        se = "not identifiable" if not np.isfinite(s) else f"+- {s:.3g}"
        print(f"  {name:28s} {b:14.7g} {unit:5s} {se:18s} (nominal {a:.7g})")
    for line in res.advice:
        print(f"  note: {line}")
    for k, s in enumerate(res.suggestions, 1):
        ori = "" if s["orientation_deg"] is None else f", orientation {' '.join(f'{v:.2f}' for v in s['orientation_deg'])} deg"
        print(f"  suggested pose {k}: position {' '.join(f'{v:.3f}' for v in s['position'])} m{ori}")
    print(f"wrote {out}/calibrated.yaml, report.md, calibration.json, residuals.png")
    return EXIT_OK
