#!/usr/bin/env python3
"""Replay bagnold's regime judgement (src/analysis/FlowRegime.cpp, docs/regimes.md) on a finished run's
thermo.csv with other [steady] settings, without rerunning it:

    scripts/rejudge.py RUN_DIR [--window W] [--tolerance T] [--stopped-ke E] [--unstable-windows N]

Prints the regime after every change of theta and at the end (a ramp, whose theta changes every
row, restarts the judgement at every row). The time series and the tilt
changes come from thermo.csv (columns time, ke_trans, ke_rot, theta, height) and summary.txt
(moving_grains)."""
import argparse, csv, math, os, sys


def judge(rows, grains, window, tol, stopped_ke, unstable_windows, liftoff_rise):
    samples, since, next_end, last_inc, blocks = [], None, None, 0.0, 0
    lowest, regime, reason, theta, steady_since = float("inf"), "transient", "", None, float("nan")
    for r in rows:
        t, th, h = float(r["time"]), float(r["theta"]), float(r["height"])
        ke = (float(r["ke_trans"]) + float(r["ke_rot"])) / grains
        if theta is None or th != theta:  # the tilt changed: judge only what follows
            if theta is not None:
                print(f"  theta {theta} -> {th} at t = {t}: regime was {regime} ({reason})")
            theta, samples, since, next_end, last_inc, blocks = th, [], t, t + window, 0.0, 0
            regime, steady_since = "transient", float("nan")
        samples.append((t, ke))
        samples = [s for s in samples if s[0] >= t - window]
        lowest = min(lowest, h)
        if lowest > 0 and h > (1 + liftoff_rise) * lowest:
            regime, reason = "unstable", "lifting off"
            continue
        if t - since < window * (1 - 1e-9) or len(samples) < 4:
            continue
        mid = t - 0.5 * window
        a = [k for (s, k) in samples if s < mid]
        b = [k for (s, k) in samples if s >= mid]
        if not a or not b:
            continue
        m1, m2, m = sum(a) / len(a), sum(b) / len(b), (sum(a) + sum(b)) / (len(a) + len(b))
        change = (m2 - m1) / m if m > 0 else 0.0
        if t >= next_end:
            inc = m2 - m1
            not_slowing = blocks == 0 or inc >= (1 - tol) * last_inc
            blocks = blocks + 1 if (change > tol and not_slowing) else (1 if change > tol else 0)
            last_inc, next_end = inc, t + window
        if max(k for (_, k) in samples) < stopped_ke:
            regime, reason, steady_since = "no_flow", "at rest for a window", float("nan")
        elif blocks >= unstable_windows:
            regime, reason, steady_since = "unstable", f"{blocks} windows of growth, not levelling off", float("nan")
        elif abs(change) <= tol:
            if regime != "steady":
                steady_since = t - window
            regime, reason = "steady", f"KE per grain {m:.4g}, change {change:+.3f}"
        else:
            regime, reason, steady_since = "transient", f"change {change:+.3f} over the last window", float("nan")
    return regime, reason, steady_since


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run_dir")
    p.add_argument("--window", type=float, default=None)
    p.add_argument("--tolerance", type=float, default=0.05)
    p.add_argument("--stopped-ke", type=float, default=1e-5)
    p.add_argument("--unstable-windows", type=int, default=3)
    p.add_argument("--liftoff-rise", type=float, default=0.5)
    a = p.parse_args()
    summary = {}
    with open(os.path.join(a.run_dir, "summary.txt")) as f:
        for line in f:
            k, _, v = line.partition(": ")
            summary.setdefault(k, v.strip())
    window = a.window
    if window is None:
        with open(os.path.join(a.run_dir, "config.resolved.toml")) as f:
            in_steady = False
            for line in f:
                in_steady = line.startswith("[steady]") or (in_steady and not line.startswith("["))
                if in_steady and line.startswith("window ="):
                    window = float(line.split("=")[1])
    with open(os.path.join(a.run_dir, "thermo.csv")) as f:
        rows = list(csv.DictReader(f))
    regime, reason, since = judge(rows, int(summary["moving_grains"]), window, a.tolerance, a.stopped_ke,
                                  a.unstable_windows, a.liftoff_rise)
    print(f"end (t = {rows[-1]['time']}): {regime} ({reason}); steady since {since}")


if __name__ == "__main__":
    sys.exit(main())
