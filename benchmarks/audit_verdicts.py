"""Independent audit of the IK verdicts of every robot kind but the planar point mass (issue 25).

The truth of each target comes from outside the IK solver:

* reachable: a DK witness. Random lengths near the chords of a random pose (in the footprint, near
  an anchor's vertical, at the footprint's edge, high under the anchors) and the DK equilibrium they
  reach (``BodyDirect``, re-verified with ``statics.verify.check``) give a pose the robot holds with
  those lengths: the IK at that pose must be ``reached`` when the witness's largest Lambda is within
  the sag bound (its tensions within the bounds), and a ``required_lambda`` above the witness's
  largest Lambda is an overstatement.
* unreachable: a linear program of the pulls (a small dense simplex in NumPy, no solver code of the
  tool). A sagging cable pulls its attachment horizontally toward its anchor with H > 0 and upward
  by at most H tan(chord elevation) (the profile is convex); a cable exactly vertical pulls straight
  up or (folded at a bottom point) down from an anchor above, down from one below. No pulls of that
  kind (every non-vertical H >= 1, by homogeneity the strict H > 0) that balance the weight, and for
  a rigid platform its moment about the centre of mass, prove that no lengths reach the pose: then
  ``unreachable`` is the only right verdict.
* required Lambda: the witness's largest Lambda, and the tool's own answer at a sag bound just below
  the required Lambda it reported (a verified solution there, or a lower required Lambda, shows it
  overstated), are the best known min-max Lambda; a required_lambda above it by 1e-6 counts.

Targets: DK witnesses; the points on an anchor's vertical at the corners and edges of the anchors'
footprint (and just beside them), where the LP decides; rigid platforms with a given orientation and,
for some witnesses, a free one. Every target is solved with each objective (sum, max, tension): a
verdict that depends on the objective is counted.

    PYTHONPATH=src .venv/bin/python benchmarks/audit_verdicts.py --robots 30 --seed 0 [--out bad.json]
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np

from cdpm_nlp.direct.pose import BodyDirect
from cdpm_nlp.inverse.solver import InverseSolver
from cdpm_nlp.model.robot import Cable, Robot
from cdpm_nlp.model.rotations import rotation
from cdpm_nlp.model.settings import InverseSettings
from cdpm_nlp.statics.verify import check, position_tol

OBJECTIVES = ("sum", "max", "tension")
KINDS = ("planar-rigid", "spatial-point", "spatial-rigid", "cogiro")


# ---------------------------------------------------------------- robots
def random_robot(seed: int, k: int) -> tuple[Robot, str, bool]:
    """Robot k of ``seed``: (robot, kind, anchors below the platform)."""
    rng = np.random.default_rng([seed, k, 25])
    kind = KINDS[k % 4]
    S = float(np.exp(rng.uniform(np.log(1.4), np.log(77.0))))
    heavy = rng.random() < 0.4
    EA = float(10 ** rng.uniform(4, 5)) if heavy else float(10 ** rng.uniform(6, 7))
    w = float(rng.uniform(0.2, 1.0)) if heavy else float(rng.uniform(0.01, 0.05))
    M = float(10 ** rng.uniform(0, 2)) * max(1.0, S / 10) ** 1.5
    below = kind != "cogiro" and rng.random() < 0.4
    H = S * rng.uniform(0.5, 0.9)
    b = S * rng.uniform(0.03, 0.08)
    if kind == "planar-rigid":
        n = int(rng.integers(3, 6))
        xs = np.sort(rng.uniform(-S / 2, S / 2, n))
        xs[0], xs[-1] = -S / 2, S / 2
        ys = H + rng.uniform(-0.1, 0.1, n) * S
        if below:
            low = rng.choice(n, size=max(1, n // 3), replace=False)
            ys[low] = rng.uniform(0.0, 0.15, low.size) * S
        att = [(float(x), float((i % 2) * b / 2)) for i, x in enumerate(np.sort(rng.uniform(-b / 2, b / 2, n)))]
        anchors = [(float(x), float(y)) for x, y in zip(xs, ys)]
        com = (0.0, float(b / 6))
    elif kind == "spatial-point":
        n = int(rng.integers(3, 9))
        phi = np.sort(rng.uniform(0, 2 * np.pi, n))
        if n == 3:
            phi = np.array([0, 2 * np.pi / 3, 4 * np.pi / 3]) + rng.uniform(-0.3, 0.3, 3)
        z = H + rng.uniform(-0.1, 0.1, n) * S
        if below and n >= 4:
            low = np.arange(n)[::2][: n // 2]
            z[low] = rng.uniform(0.0, 0.15, low.size) * S
        anchors = [(float(S / 2 * np.cos(p)), float(S / 2 * np.sin(p)), float(zz)) for p, zz in zip(phi, z)]
        att = [None] * n
        com = None
    elif kind == "spatial-rigid":
        n = int(rng.integers(6, 9))
        phi = np.sort(rng.uniform(0, 2 * np.pi, n)) + rng.uniform(0, 2 * np.pi)
        z = H + rng.uniform(-0.05, 0.05, n) * S
        if below:
            z[::2] = rng.uniform(0.0, 0.15, z[::2].size) * S
        anchors = [(float(S / 2 * np.cos(p)), float(S / 2 * np.sin(p)), float(zz)) for p, zz in zip(phi, z)]
        att = [(float(b / 2 * np.cos(p + (-1) ** i * 0.4)), float(b / 2 * np.sin(p + (-1) ** i * 0.4)),
                float(((i + (1 if below else 0)) % 2) * b / 2)) for i, p in enumerate(phi)]
        com = (0.0, 0.0, float(b / 6))
    else:
        n = 8
        X, Y = S / 2, S * rng.uniform(0.3, 0.4)
        corners = [(-X, -Y), (-X, Y), (X, Y), (X, -Y)]
        anchors, att = [], []
        for i in range(8):
            cx, cy = corners[i // 2]
            anchors.append((cx + rng.uniform(-0.02, 0.02) * S, cy + rng.uniform(-0.02, 0.02) * S, H))
            att.append((float(-np.sign(cx) * b / 2), float(np.sign(cy) * rng.uniform(0.2, 0.5) * b), float((i % 2) * b)))
        com = (0.0, 0.0, float(b / 4))
    cables = tuple(Cable(tuple(a), EA, w, attachment=None if p is None else tuple(p)) for a, p in zip(anchors, att))
    return Robot(cables, M, 9.81, f"audit-{kind}-{seed}-{k}", center_of_mass=com), kind, bool(below)


# ---------------------------------------------------------------- the LP of the pulls
def _phase1(A: np.ndarray, b: np.ndarray) -> float:
    """min sum of artificials of {A x = b, x >= 0} by the simplex method (Bland's rule): 0 iff feasible."""
    A, b = A.copy(), b.copy()
    neg = b < 0
    A[neg], b[neg] = -A[neg], -b[neg]
    m, n = A.shape
    T = np.zeros((m + 1, n + m + 1))
    T[:m, :n], T[:m, n:n + m], T[:m, -1] = A, np.eye(m), b
    basis = list(range(n, n + m))
    T[m, :] = -T[:m, :].sum(axis=0)
    T[m, n:n + m] = 0.0
    eps = 1e-11 * max(1.0, float(np.max(np.abs(T))))
    for _ in range(5000):
        cols = np.flatnonzero(T[m, :-1] < -eps)
        if cols.size == 0:
            break
        j = int(cols[0])
        col = T[:m, j]
        ok = col > eps
        if not ok.any():
            break
        ratio = np.where(ok, T[:m, -1] / np.where(ok, col, 1.0), np.inf)
        rmin = ratio.min()
        i = int(min((r for r in np.flatnonzero(ratio <= rmin + 1e-12 * max(1.0, abs(rmin)))), key=lambda r: basis[r]))
        T[i] /= T[i, j]
        for r in range(m + 1):
            if r != i and T[r, j] != 0.0:
                T[r] -= T[r, j] * T[i]
        basis[i] = j
    return float(-T[m, -1])


def no_balance(robot: Robot, position, angles) -> float:
    """Infeasibility of the pulls' LP at a pose (module docstring), relative: > 0 proves unreachable."""
    d = robot.dim
    P = robot.attachment_world(position, angles)
    D = robot.anchors - P
    rho = np.linalg.norm(D[:, :-1], axis=1)
    arm = (P - (np.asarray(position) + (rotation(angles, d) @ robot.com if robot.rigid else 0.0))) / max(robot.size, 1e-9)
    cols, const = [], np.zeros(d + (0 if not robot.rigid else (1 if d == 2 else 3)))

    def wrench(f, r):
        if not robot.rigid:
            return f
        m = [r[0] * f[1] - r[1] * f[0]] if d == 2 else np.cross(r, f)
        return np.concatenate([f, m])

    for i in range(robot.n):
        if rho[i] <= 1e-12 * robot.span:
            up = np.zeros(d)
            up[-1] = 1.0
            cols.append(wrench(-up, arm[i]))  # down: from an anchor below, or folded from one above
            if D[i, -1] > 0:
                cols.append(wrench(up, arm[i]))
            continue
        e = D[i, :-1] / rho[i]
        fH = np.concatenate([e, [D[i, -1] / rho[i]]])
        cols.append(wrench(fH, arm[i]))  # H' (H = 1 + H')
        const += wrench(fH, arm[i])
        down = np.zeros(d)
        down[-1] = -1.0
        cols.append(wrench(down, arm[i]))  # u: the end slope below the chord's
    g = np.zeros_like(const)
    g[d - 1] = -1.0
    cols.append(g)  # s' (weight 1 + s', carried by the pulls: net force sum f - W e_z = 0)
    A = np.column_stack(cols)
    rhs = -const - g
    return _phase1(A, rhs) / max(1.0, float(np.abs(rhs).max()))


# ---------------------------------------------------------------- targets
def _hull_order(xy: np.ndarray) -> list[int]:
    """Indices of the horizontal footprint's hull vertices, counter-clockwise (monotone chain)."""
    if xy.shape[1] == 1:
        return [int(np.argmin(xy[:, 0])), int(np.argmax(xy[:, 0]))]
    idx = sorted(range(len(xy)), key=lambda i: (xy[i, 0], xy[i, 1]))

    def half(seq):
        out = []
        for i in seq:
            while len(out) >= 2:
                a, b = xy[out[-2]], xy[out[-1]]
                if (b[0] - a[0]) * (xy[i, 1] - a[1]) - (b[1] - a[1]) * (xy[i, 0] - a[0]) <= 0:
                    out.pop()
                else:
                    break
            out.append(i)
        return out
    lo, hi = half(idx), half(idx[::-1])
    return lo[:-1] + hi[:-1]


def witness(dk: BodyDirect, robot: Robot, p, ang, L0, tmin):
    """(position, angles, L0, largest Lambda) of the DK equilibrium of L0 from (p, ang), or None."""
    res = dk.solve(L0, start=(p, ang))
    if not res.solved:
        return None
    c = res.cables
    h = np.array([x.h for x in c]).reshape(robot.n, -1)
    V = np.array([x.V for x in c])
    a = np.zeros(0) if res.angles is None else np.asarray(res.angles)
    if not check(robot, res.position, a, h, V, L0).ok(position_tol(robot)):
        return None
    if min(x.tension_end for x in c) < 2 * tmin or max(max(x.tension_end, x.tension_anchor) for x in c) > 0.5 * robot.EA.min():
        return None
    lam = float(np.max(L0 / np.linalg.norm(robot.attachment_world(res.position, a) - robot.anchors, axis=1)))
    return np.asarray(res.position, float), a, L0, lam


def targets(robot: Robot, rng: np.random.Generator, count: int):
    """(label, position, angles, free, witness Lambda or None, LP infeasibility or None)."""
    d, A = robot.dim, robot.anchors
    lo, hi = A.min(axis=0), A.max(axis=0)
    top = float(np.max(A[:, -1]))
    depth = max(top - float(np.min(A[:, -1])), 0.4 * robot.span)
    dk = BodyDirect(robot)
    tmin = 1e-3 * robot.weight
    zero = np.zeros(robot.n_angles)
    out = []
    hull = _hull_order(A[:, :-1])

    def add_witness(label, p, spread):
        ang = rng.uniform(-0.08, 0.08, robot.n_angles) if robot.rigid else zero
        chord = np.linalg.norm(robot.attachment_world(p, ang) - A, axis=1)
        L0 = chord * (1.0 + rng.uniform(*spread, robot.n))
        got = witness(dk, robot, p, ang, L0, tmin)
        if got is not None:
            free = bool(robot.rigid and rng.random() < 0.25)
            out.append((label, got[0], got[1], free, got[3], None))
        return got is not None

    tries = 0
    while len(out) < count - 4 and tries < 4 * count:
        tries += 1
        kind = rng.choice(["inside", "inside", "vertical", "edge", "high"])
        p = lo + rng.uniform(0.25, 0.75, d) * (hi - lo)
        p[-1] = top - rng.uniform(0.3, 0.9) * depth
        spread = (-0.003, 0.06)
        if kind == "vertical":
            i = int(rng.integers(robot.n))
            p[:-1] = A[i, :-1] - (robot.attachments[i, :-1] if robot.rigid else 0) + rng.uniform(-0.01, 0.01, d - 1) * robot.span
            if A[i, -1] < p[-1]:
                continue
        elif kind == "edge":
            k = int(rng.integers(len(hull)))
            f = rng.uniform(0.2, 0.8)
            q = (1 - f) * A[hull[k], :-1] + f * A[hull[(k + 1) % len(hull)], :-1]
            c = A[:, :-1].mean(axis=0)
            p[:-1] = q + rng.uniform(0.03, 0.12) * (c - q)
        elif kind == "high":
            p[-1] = top - rng.uniform(0.03, 0.12) * depth
            spread = (-0.002, 0.01)
        add_witness(kind, p, spread)
    # on an anchor's vertical at a footprint corner and on an edge, and just beside them: the LP decides
    for k in range(4):
        i = hull[int(rng.integers(len(hull)))]
        if k % 2 == 0:
            q = A[i, :-1].copy()
            label = "corner-vertical"
        else:
            j = hull[(hull.index(i) + 1) % len(hull)]
            q = (1 - (f := rng.uniform(0.2, 0.8))) * A[i, :-1] + f * A[j, :-1]
            label = "edge-line"
        if k >= 2:
            q = q + 1e-3 * robot.span * rng.normal(size=d - 1)
            label += "-beside"
        z = min(top, float(A[i, -1])) - rng.uniform(0.2, 0.7) * depth
        ang = zero
        p = np.concatenate([q - (robot.attachments[i, :-1] if robot.rigid else 0), [z]])
        out.append((label, p, ang, False, None, no_balance(robot, p, ang)))
    return out


# ---------------------------------------------------------------- the audit
def audit(seed: int, robots: int, count: int, verbose: bool = False):
    rows, t_solve, n_solve, t_probe = [], 0.0, 0, [0.0]
    for k in range(robots):
        robot, kind, below = random_robot(seed, k)
        rng = np.random.default_rng([seed, k, 7])
        ik = InverseSolver(robot, InverseSettings(max_strain=1.0))
        probe = InverseSolver(robot, InverseSettings(max_strain=1.0))
        for label, p, ang, free, lam_w, infeas in targets(robot, rng, count):
            if lam_w is not None:
                lm = lam_w * (1 + rng.uniform(0.001, 0.03)) if rng.random() < 0.6 else lam_w * (1 - rng.uniform(0.001, 0.02))
            else:
                lm = float(rng.uniform(1.02, 1.2))
            deg = None if not robot.rigid or free else np.degrees(ang)
            verdicts, req = {}, {}
            for obj in OBJECTIVES:
                t0 = time.perf_counter()
                try:
                    res = ik.solve(p, deg, free_orientation=free, lambda_max=lm, objective=obj)
                except Exception as exc:  # an error is a failed verdict here (recorded)
                    verdicts[obj], req[obj] = f"error: {exc}", None
                    continue
                finally:
                    t_solve += time.perf_counter() - t0
                    n_solve += 1
                verdicts[obj] = res.status.value
                req[obj] = res.required_lambda
                if res.reached:
                    v = res.verification
                    assert v.ok(position_tol(robot)), "reached without verification"
            # the best known min-max Lambda: the tool again, asked for a sag bound just below its required Lambda
            known = None
            need = [v for v in req.values() if v is not None]
            if need:
                t0 = time.perf_counter()
                res = probe.solve(p, deg, free_orientation=free, lambda_max=min(need) * (1 - 1e-6), objective="max")
                t_probe[0] += time.perf_counter() - t0
                if res.reached:
                    known = float(np.max(res.aspect_ratios))
                elif res.required_lambda is not None:
                    known = float(res.required_lambda)
            rows.append(dict(seed=seed, robot=k, kind=kind, below=below, label=label, position=list(map(float, p)),
                             angles=list(map(float, ang)), free=free, lambda_max=lm, witness=lam_w, lp=infeas, known=known,
                             verdicts=verdicts, required=req))
            if verbose:
                print(k, kind, below, label, verdicts, lam_w, lm, infeas, req, known, flush=True)
    print(f"probes (sag bound just below the required Lambda): {t_probe[0]:.0f} s")
    return rows, t_solve, n_solve


def judge(row) -> list[str]:
    """The faults of one target's verdicts."""
    out = []
    v = row["verdicts"]
    if len(set(v.values())) > 1:
        out.append("objective-dependent")
    lp_proof = row["lp"] is not None and row["lp"] > 1e-7
    best = min(x for x in (row["witness"], row.get("known"), np.inf) if x is not None)  # best known min-max Lambda
    for obj, s in v.items():
        if s.startswith("error"):
            out.append(f"error:{obj}")
        if best <= row["lambda_max"] * (1 - 1e-9) and s == "unreachable":
            out.append(f"wrong-unreachable:{obj}")
        if lp_proof and s == "reached":
            out.append(f"wrong-reached:{obj}")
        r = row["required"][obj]
        if r is not None and r > best * (1 + 1e-6):
            out.append(f"overstated:{obj}")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", type=int, default=30)
    ap.add_argument("--targets", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path)
    ap.add_argument("--verbose", action="store_true")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    rows, t_solve, n_solve = audit(args.seed, args.robots, args.targets, args.verbose)
    per = defaultdict(Counter)
    faults = defaultdict(Counter)
    bad = []
    for row in rows:
        key = row["kind"] + ("/below" if row["below"] else "")
        for s in row["verdicts"].values():
            per[key][s if not s.startswith("error") else "error"] += 1
        for f in judge(row):
            faults[key][f.split(":")[0]] += 1
        if judge(row) or any(s != "reached" and s != "unreachable" for s in row["verdicts"].values()):
            bad.append(dict(row, faults=judge(row)))
    total = Counter()
    for key in sorted(per):
        total.update(per[key])
        print(f"{key:22s} {dict(per[key])}  faults {dict(faults[key])}")
    fails = sum(v for s, v in total.items() if s not in ("reached", "unreachable"))
    allf = Counter()
    for f in faults.values():
        allf.update(f)
    print(f"total {dict(total)}; failed {100 * fails / max(1, sum(total.values())):.2f} %; faults {dict(allf)}")
    by_label = defaultdict(Counter)
    for row in rows:
        for s in row["verdicts"].values():
            by_label[row["label"]][s] += 1
    print("by target:", {k: dict(v) for k, v in sorted(by_label.items())})
    print(f"{n_solve} solves, {t_solve / max(n_solve, 1) * 1e3:.0f} ms each; wall {time.perf_counter() - t0:.0f} s")
    if args.out:
        args.out.write_text(json.dumps(bad, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
