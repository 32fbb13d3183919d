#!/usr/bin/env python3
"""Rebuilds docs/results.md, the table of the paper's quantitative claims against bagnold's own
runs, from the artifacts stored under docs/results/ (each campaign folder: one sub-folder per run
with `bagnold analyze`'s summary.json, summary.txt and `bagnold judge`'s verdicts). Nothing in the
table is typed in by hand but the paper's values and the claims still unmeasured.

    scripts/results_table.py [--check]

--check rebuilds the table in memory and exits 1 if docs/results.md differs (a stale table)."""
import argparse
import json
import math
import os
import re
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RESULTS = os.path.join(ROOT, "docs", "results")


def summary_txt(path):
    values = {}
    for line in open(path, encoding="utf-8"):
        key, _, value = line.rstrip("\n").partition(": ")
        values.setdefault(key, value)
    return values


def steady_evidence(run_dir):
    """The judge verdict over the longest window stored for the run."""
    best = None
    for name in os.listdir(run_dir):
        m = re.match(r"judge(?:-window(\d+))?\.txt$", name)
        if not m:
            continue
        text = open(os.path.join(run_dir, name), encoding="utf-8").read()
        window = re.search(r"with window (\d+(?:\.\d+)?)", text)
        end = re.search(r"^end \(t = [^)]*\): (\w+)", text, re.M)
        since = re.search(r"^steady since: (\S+)", text, re.M)
        if window and end:
            w = float(window.group(1))
            if best is None or w > best[0]:
                best = (w, end.group(1), since.group(1) if since else "nan")
    if best is None:
        return "no judgement stored"
    w, verdict, since = best
    return "%s with W = %g%s" % (verdict, w, "" if since == "nan" else " since t = %s" % since)


def load_campaign(name):
    """Every run of a campaign folder: its analysis, summary and steadiness. Runs whose summary.txt
    predates the commit line take the commit the campaign's README names."""
    folder = os.path.join(RESULTS, name)
    readme = open(os.path.join(folder, "README.md"), encoding="utf-8").read()
    made_by = re.search(r"run from\s+commit ([0-9a-f]{7,40})", readme)
    runs = []
    for sub in sorted(os.listdir(folder)):
        d = os.path.join(folder, sub)
        if not os.path.isfile(os.path.join(d, "summary.json")):
            continue
        a = json.load(open(os.path.join(d, "summary.json"), encoding="utf-8"))
        s = summary_txt(os.path.join(d, "summary.txt"))
        if "commit" not in s and made_by:
            s["commit"] = made_by.group(1)
        runs.append({"name": sub, "dir": os.path.relpath(d, ROOT), "analysis": a, "summary": s,
                     "steady": steady_evidence(d)})
    return runs


def fit_power_law(points):
    """Least squares of ln y = ln c + alpha ln x, unweighted: the stored errors, from windows
    shorter than the slow swings of the kinetic energy, are too small to weight by
    (docs/results/H3-alpha/README.md), so alpha's standard error comes from the scatter about the
    line, with n - 2 degrees of freedom."""
    xs = [math.log(x) for x, _, _ in points]
    ys = [math.log(y) for _, y, _ in points]
    n = len(points)
    mx, my = sum(xs) / n, sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in xs)
    alpha = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx
    resid = [y - my - alpha * (x - mx) for x, y in zip(xs, ys)]
    err = math.sqrt(sum(r * r for r in resid) / max(n - 2, 1) / sxx)
    return alpha, err, n - 2


def value(v, digits=3):
    """A value with its error, the value rounded to the error's first significant digit."""
    if v is None or v.get("value") is None:
        return "n/a"
    if not v.get("error"):
        return "%.*g" % (digits, v["value"])
    decimals = max(0, -int(math.floor(math.log10(abs(v["error"])))))
    return "%.*f ± %.1g" % (decimals, v["value"], v["error"])


def run_cell(r):
    s = r["summary"]
    return "`%s` (%s, H = %s, N = %s, %s steps, commit %s): %s" % (
        r["dir"], os.path.basename(s.get("scene", "?")), "%g" % r["analysis"]["pile_H"], s.get("moving_grains", "?"),
        s.get("steps_done", "?"), s.get("commit", "?"), r["steady"])


def rows_h3_alpha(runs):
    rows = []
    points = [(r["analysis"]["pile_H"], r["analysis"]["v_rms"]["value"], r["analysis"]["v_rms"]["error"])
              for r in runs if r["analysis"]["v_rms"]["value"]]
    runs_text = "; ".join("H = %g (to t = %.0f): %s" % (r["analysis"]["pile_H"], float(r["summary"].get("final_time", "nan")),
                                                       r["steady"]) for r in runs)
    unsteady = ["%g" % r["analysis"]["pile_H"] for r in runs if not r["steady"].startswith("steady")]
    if len(points) >= 3:
        alpha, err, dof = fit_power_law(points)
        heights = ", ".join("%g" % p[0] for p in points)
        off = abs(alpha - 1.52) / math.hypot(err, 0.05)
        verdict = ("agrees, %.1f combined σ off" if off <= 2 else "differs, %.1f combined σ off") % off
        if unsteady:  # a fit through a pile still changing is no measurement yet
            steady_points = [p for p in points if "%g" % p[0] not in unsteady]
            verdict = "not a measurement yet: H = %s not steady" % ", ".join(unsteady)
            if len(steady_points) >= 3:
                a2, e2, _ = fit_power_law(steady_points)
                verdict += "; the steady heights alone give %.2f ± %.2f" % (a2, e2)
        rows.append(("α of ⟨v²⟩^½ ∝ H^α, Model H3 at 24° (Fig. 19b)", "1.52 ± 0.05",
                     "%.2f ± %.2f (H = %s; error from the scatter about the line, %d degree%s of freedom)" % (
                         alpha, err, heights, dof, "" if dof == 1 else "s"),
                     "docs/results/H3-alpha/ (10 × 10 base): " + runs_text, verdict))
    steady = [r for r in runs if r["steady"].startswith("steady")] or runs
    tallest = max(steady, key=lambda r: r["analysis"]["pile_H"])  # the rheology of the tallest steady pile
    a = tallest["analysis"]
    where = run_cell(tallest)
    tan = a["tan_theta"]
    sr = a["shear_ratio"]
    rows.append(("σ_xz/σ_zz = tan θ in the bulk (Fig. 13), H3 at 24°", "tan 24° = %.4f" % tan, value(sr, 4), where,
                 "agrees" if abs(sr["value"] - tan) <= max(3 * sr["error"], 0.01 * tan) else "differs"))
    c = a["cauchy"]
    rows.append(("σ_zz(z) = g cos θ ∫_z ρ dz′, the weight of the grains above (Fig. 13)", "equal",
                 "rms %.2g %%, max %.2g %% off in the bulk" % (100 * c["rms_rel_dev"], 100 * c["max_rel_dev"]), where,
                 "agrees" if c["max_rel_dev"] < 0.01 else "differs"))
    syy, sxx = a["syy_over_szz"], a["syy_over_sxx"]
    lo, hi = 1 - syy["value"], 1 - sxx["value"]
    rows.append(("σ_yy below σ_zz and σ_xx by 15–20 % (3D)", "15–20 %",
                 "%.1f %% below σ_zz, %.1f %% below σ_xx" % (100 * lo, 100 * hi), where,
                 "agrees" if 0.13 <= min(lo, hi) and max(lo, hi) <= 0.22 else "differs"))
    chi = a["chi"]
    rows.append(("χ = (σ_zz − σ_xx)/σ_zz small, neither monotonic in θ nor of one sign (Fig. 16)",
                 "small (no value in the text)", value(chi, 2), where,
                 "small at this angle (|χ| = %.2g); the θ dependence not measured" % abs(chi["value"])))
    k = a["kinetic_share"]
    rows.append(("kinetic share of the stress about 1 %", "about 1 %",
                 "σ_zz: %s %%, σ_xz: %s %%" % (value({"value": 100 * k["zz"]["value"], "error": 100 * k["zz"]["error"]}, 2),
                                              value({"value": 100 * k["xz"]["value"], "error": 100 * k["xz"]["error"]}, 2)),
                 where, "agrees" if k["zz"]["value"] < 0.03 else "differs"))
    ar, av = a["A_bag_rheology"], a["A_bag_velocity"]
    rows.append(("Bagnold rheology γ̇ = A √σ_xz in the bulk, one A for profile and rheology (Figs. 4, 17)",
                 "one A at each θ", "A from σ_xz(γ̇): %s; from the v_x(z) fit: %s" % (value(ar, 3), value(av, 3)), where,
                 "agrees" if abs(ar["value"] - av["value"]) <= 0.03 * ar["value"] else "differs by %.0f %%" % (
                     100 * abs(ar["value"] - av["value"]) / ar["value"])))
    return rows


def rows_budget(runs):
    """The energy budget's split (no claim of the paper: the budget is bagnold's own diagnostic)."""
    cells, where, balanced = [], [], True
    for r in sorted(runs, key=lambda r: -r["analysis"]["theta_deg"]):
        judge = open(os.path.join(ROOT, r["dir"], "judge-window30.txt"), encoding="utf-8").read()
        m = re.search(r"in - out (\S+) \+- (\S+) .*friction ([0-9.]+) %, collisions ([0-9.]+) %", judge)
        ok = re.search(r"^budget balance: balanced$", judge, re.M) is not None
        balanced = balanced and ok
        cells.append("%g°: friction %s %%, dashpots %s %% (in − out %s ± %s, %s)" % (
            r["analysis"]["theta_deg"], m.group(3), m.group(4), m.group(1), m.group(2),
            "balanced" if ok else "not balanced"))
        where.append(run_cell(r))
    return [("Where the energy goes: sliding friction against the dashpots, Model L3 (bagnold's energy budget; "
             "H = 40 at 20, 22, 24° to follow)", "not given", "; ".join(cells), "; ".join(where),
             "power in = power out within its error in every run" if balanced else "a run is not balanced")]


UNMEASURED = [
    ("Bagnold profiles and γ̇ = A √σ_xz at H = 40 for θ = 20, 22, 24° in Model L3; A_Bag(θ) → 0 at θ_r (Figs. 4, 17, 18)",
     "A → 0 at θ_r", "in progress (docs/results/L3-H40/): 24° not yet steady after 400 time units"),
    ("φ(θ) in the bulk, linear; φ_max = 0.590(5) and θ_r ≈ 19.4° from flow arrest at large H (Model L3)",
     "φ_max = 0.590(5), θ_r ≈ 19.4°", "not yet run"),
    ("Mohr angle 2φ(z) and the surface layer's width δ (Figs. 14, 15)", "δ grows slightly towards θ_r",
     "measured per run by `bagnold analyze` (stress_angle); not yet compared at several θ"),
    ("Fig. 2 in 3D: θ_stop(H) and the unstable boundary for H = 10–40", "phase diagram",
     "in progress (docs/results/L3-stop/): H = 10 stops between 22° and 23°, H = 20 between 20.5° and 21°; "
     "H = 30, 40 and the unstable boundary not yet run"),
]


def build():
    lines = ["# The paper's results from bagnold's own runs", "",
             "Generated by `scripts/results_table.py` from the artifacts under `docs/results/`; do not edit by hand.",
             "Paper: Silbert et al., Phys. Rev. E 64, 051302 (2001). Each run names its folder (resolved scene,",
             "summary.txt, thermo.csv.gz, `bagnold analyze`'s summary.json, `bagnold judge`'s verdicts), its",
             "scene, height, moving grains, steps and commit, and its steady-state evidence by the trend test",
             "(docs/regimes.md) over the longest window judged. Errors are block errors over the profile windows",
             "unless stated; they do not include the slow swings that outlast a window.", "",
             "| claim | paper | bagnold ± error | runs | verdict |", "| --- | --- | --- | --- | --- |"]
    for row in rows_h3_alpha(load_campaign("H3-alpha")) + rows_budget(load_campaign("L3-budget")):
        lines.append("| " + " | ".join(row) + " |")
    for claim, paper, status in UNMEASURED:
        lines.append("| %s | %s | — | — | %s |" % (claim, paper, status))
    return "\n".join(lines) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--check", action="store_true")
    args = ap.parse_args()
    text = build()
    path = os.path.join(ROOT, "docs", "results.md")
    if args.check:
        same = os.path.exists(path) and open(path, encoding="utf-8").read() == text
        print("docs/results.md is %s" % ("up to date" if same else "stale: run scripts/results_table.py"))
        return 0 if same else 1
    open(path, "w", encoding="utf-8").write(text)
    print("wrote %s" % os.path.relpath(path, ROOT))
    return 0


if __name__ == "__main__":
    sys.exit(main())
