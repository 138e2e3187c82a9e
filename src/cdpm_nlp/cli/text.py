"""What the commands print and write about one solution, the same for every robot kind: the pose
line, the cable table, the verification line, the --csv file of the cables and the --plot figure."""
from __future__ import annotations

import math
from pathlib import Path

from cdpm_nlp.model.rotations import wrapped_degrees

AXES = ("X", "Y", "Z")


def kind(robot) -> str:
    """'planar point mass', 'spatial rigid platform', ..."""
    return f"{'spatial' if robot.dim == 3 else 'planar'} {'rigid platform' if robot.rigid else 'point mass'}"


def position_text(position) -> str:
    return ", ".join(f"{a.lower()} = {v:.9g}" for a, v in zip(AXES, position)) + " m"


def pose_line(robot, position, angles) -> str:
    """``x = .., y = .. m`` and, for a rigid platform, its angles [deg] (``angles`` in radians)."""
    if not robot.rigid:
        return position_text(position)
    names = ("theta",) if robot.dim == 2 else ("roll", "pitch", "yaw")
    ang = ", ".join(f"{n} = {a:.9g}" for n, a in zip(names, wrapped_degrees(angles)))
    return f"{position_text(position)}, {ang} deg"


def pose_title(robot, position, angles) -> str:
    """A figure title's pose: ``pose_line`` rounded to 1e-6 m and deg (``plots.pose_label``)."""
    from cdpm_nlp.plots import pose_label

    return pose_label(position, [math.degrees(a) for a in angles] if robot.rigid else None)


def print_cables(robot, cables) -> None:
    """The table of cable states; in space H is the horizontal tension's magnitude |h|."""
    hname = "|h| [N]" if robot.dim == 3 else "H [N]"
    print(f"  {'cable':>5} {hname:>11} {'V [N]':>11} {'L0 [m]':>11} {'L [m]':>11} "
          f"{'T_end [N]':>11} {'T_anc [N]':>11} {'Lambda':>9}")
    for i, c in enumerate(cables, 1):
        print(f"  {i:>5} {c.H:11.5g} {c.V:11.5g} {c.L0:11.6g} {c.length:11.6g} "
              f"{c.tension_end:11.5g} {c.tension_anchor:11.5g} {c.aspect_ratio:9.5f}")
    cmd = commanded_fields(robot, cables)
    if cmd:
        print("  commanded (winch) lengths L0 - length_offset [m]: "
              + " ".join(f"{v:.6g}" for v in cmd["commanded_lengths"]))


def commanded_fields(robot, cables) -> dict:
    """{"commanded_lengths": [...]} [m] where the robot's cables have length offsets, else {}
    (every output without offsets stays as it was)."""
    from cdpm_nlp.model.offsets import commanded, has_offsets

    if not cables or not has_offsets(robot):
        return {}
    return {"commanded_lengths": [float(v) for v in commanded(robot, [c.L0 for c in cables])]}


def verification_line(robot, v) -> str:
    """The independent check's errors; the moment error only where there is a moment balance."""
    line = (f"  verification: max position error {v.max_position_error:.2e} m, equilibrium error "
            f"{v.equilibrium_error:.2e} (of the weight)")
    return line + (f", moment error {v.moment_error:.2e}" if robot.rigid else "")


def start_hint(robot) -> str:
    """What an unstable DK answer tells the user: another equilibrium may be the one expected."""
    names = " ".join(AXES[:robot.dim]) + ("" if not robot.rigid else " THETA" if robot.dim == 2 else
                                          " ROLL PITCH YAW")
    what = "platform" if robot.rigid else "end-effector"
    return (f"an unstable equilibrium (a real {what} leaves it); the lengths may have others: give --start "
            f"{names} near the pose you expect, or list them with --all")


def cables_csv(robot, cables, position) -> str:
    """One row per cable, units in the header (the same columns for every kind)."""
    ax = [a.lower() for a in AXES[:robot.dim]]
    head = (["cable"] + [f"anchor_{a}_m" for a in ax] + [f"attachment_{a}_m" for a in ax]
            + ["H_N", "V_N", "L0_m", "length_m", "tension_anchor_N", "tension_end_N", "lambda"]
            + [f"force_{a}_N" for a in ax])
    rows = [",".join(head)]
    for i, c in enumerate(cables):
        vals = [*robot.anchors[i], *c.attachment_world, c.H, c.V, c.L0, c.length, c.tension_anchor, c.tension_end,
                c.aspect_ratio, *c.force_on_platform]
        rows.append(",".join([str(i + 1)] + [repr(float(v)) for v in vals]))
    return "\n".join(rows) + "\n"


def write_solution_files(args, robot, res, title: str) -> None:
    """--csv and --plot of one solved DK or reached IK answer (written atomically)."""
    from cdpm_nlp.io import write_text

    if args.csv is not None:
        write_text(args.csv, cables_csv(robot, res.cables, res.position))
    if args.plot is not None:
        from cdpm_nlp.plots import solution_figure

        solution_figure(robot, res.cables, res.position, Path(args.plot), title)
