#!/usr/bin/env python3
"""Rebuilds docs/results.md, the table of the paper's quantitative claims against bagnold's own
runs, from the artifacts stored under docs/results/ (each campaign folder: one sub-folder per run
with `bagnold analyze`'s summary.json, summary.txt and `bagnold judge`'s verdicts). Nothing in the
table is typed in by hand but the paper's values and the claims still unmeasured. Also draws
Fig. 2(b), the 3D phase diagram, from the down-scans' summaries (with matplotlib).

    scripts/results_table.py [--check]

--check rebuilds the table in memory and exits 1 if docs/results.md differs (a stale table)."""
import argparse
import collections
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


def judged_windows(run_dir):
    """{window: (verdict, steady since)} of every `bagnold judge` verdict stored for the run."""
    found = {}
    for name in sorted(os.listdir(run_dir)):
        if re.match(r"judge(?:-window(\d+))?\.txt$", name):
            text = open(os.path.join(run_dir, name), encoding="utf-8").read()
            window = re.search(r"with window (\d+(?:\.\d+)?)", text)
            end = re.search(r"^end \(t = [^)]*\): (\w+)", text, re.M)
            since = re.search(r"^steady since: (\S+)", text, re.M)
            if window and end:
                found.setdefault(float(window.group(1)), (end.group(1), since.group(1) if since else "nan"))
    return found


def steady_evidence(run_dir):
    """The judge verdict over the longest window stored for the run."""
    judged = judged_windows(run_dir)
    if not judged:
        return "no judgement stored"
    w = max(judged)
    verdict, since = judged[w]
    return "%s with W = %g%s" % (verdict, w, "" if since == "nan" else " since t = %s" % since)


def load_campaign(name):
    """Every run of a campaign folder: its analysis, summary and steadiness. Runs whose summary.txt
    predates the commit line take the commit the campaign's README names."""
    folder = os.path.join(RESULTS, name)
    readme_path = os.path.join(folder, "README.md")
    readme = open(readme_path, encoding="utf-8").read() if os.path.exists(readme_path) else ""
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
        # what was checked: the exponent against the effective height h (which leaves out the base
        # layer) and without the smallest pile, whose slow swings are largest
        by_h = [(r["analysis"]["h"]["value"], r["analysis"]["v_rms"]["value"], 0) for r in runs if r["analysis"]["v_rms"]["value"]]
        checks = ["against the effective height h, %.3f ± %.1g" % fit_power_law(by_h)[:2]]
        if len(points) >= 4:
            by_height = sorted(points)
            checks.append("without H = %g, %.3f ± %.1g" % ((by_height[0][0],) + fit_power_law(by_height[1:])[:2]))
        if off > 2:
            verdict += " (checked: %s; the box, 10 × 10 against the paper's 20 × 10, not yet)" % "; ".join(checks)
        if unsteady:  # a fit through a pile still changing is no measurement yet
            steady_points = [p for p in points if "%g" % p[0] not in unsteady]
            verdict = "not a measurement yet: H = %s not steady" % ", ".join(unsteady)
            if len(steady_points) >= 3:
                a2, e2, _ = fit_power_law(steady_points)
                verdict += "; the steady heights alone give %.2f ± %.2f" % (a2, e2)
        rows.append(("α of ⟨v²⟩^½ ∝ H^α, Model H3 at 24° (Fig. 19b; plot: docs/results/H3-alpha/alpha.png)", "1.52 ± 0.05",
                     "%.2f ± %.2f (H = %s; error from the scatter about the line, %d degree%s of freedom)" % (
                         alpha, err, heights, dof, "" if dof == 1 else "s"),
                     "docs/results/H3-alpha/ (10 × 10 base): " + runs_text, verdict))
    steady = [r for r in runs if r["steady"].startswith("steady")] or runs
    tallest = max(steady, key=lambda r: r["analysis"]["pile_H"])  # the rheology of the tallest steady pile
    a = tallest["analysis"]
    where = run_cell(tallest)
    tan = a["tan_theta"]
    sr = a["shear_ratio"]
    rows.append(("σ_xz/σ_zz = tan θ in the bulk (Fig. 15), H3 at 24°", "tan 24° = %.4f" % tan, value(sr, 4), where,
                 "agrees" if abs(sr["value"] - tan) <= max(3 * sr["error"], 0.01 * tan) else "differs"))
    c = a["cauchy"]
    rows.append(("σ_zz(z) = g cos θ ∫_z ρ dz′, the weight of the grains above (Fig. 15)", "equal",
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


def rows_h40_unsteady(runs):
    """The paper's H = 40 angles with no steady run here: what the run did instead, from its
    summary and the verdicts stored beside it (docs/results/L3-H40/theta*/)."""
    rows = []
    steady = [r["analysis"]["theta_deg"] for r in runs if r["steady"].startswith("steady")]
    folder = os.path.join(RESULTS, "L3-H40")
    for sub in sorted(os.listdir(folder)):
        path = os.path.join(folder, sub, "summary.txt")
        if not os.path.isfile(path):
            continue
        s = summary_txt(path)
        theta = float(s.get("final_theta", "nan"))
        if any(abs(theta - t) < 1e-9 for t in steady) or all(abs(theta - t) > 1e-9 for t in H40_ANGLES):
            continue
        d = os.path.join(folder, sub)
        run = {"dir": os.path.relpath(d, ROOT), "summary": s, "analysis": {"pile_H": float(s["pile_H"])},
               "steady": steady_evidence(d)}
        rows.append(("Bagnold rheology γ̇ = A √σ_xz in the bulk at H = 40, θ = %g° (Model L3; Figs. 4, 17, 18)" % theta,
                     "one A from profile and rheology at each θ",
                     "no steady flow to fit: %s at t = %s (%s)" % (s.get("regime", "?"), s.get("final_time", "?"),
                                                                  s.get("regime_reason", "")),
                     run_cell(run),
                     "not measurable here: the pile %s at this angle (docs/results/L3-H40/README.md); the A_Bag(θ) row "
                     "uses the steady angles" % ("stops" if s.get("regime") == "no_flow" else
                                                 "still changes after %s time units" % s.get("final_time", "?"))))
    return rows


def rows_h40(runs):
    """Model L3 at H = 40 (docs/results/L3-H40/): the bulk rheology of each steady angle."""
    rows = []
    for r in runs:
        if not r["steady"].startswith("steady"):
            continue
        a = r["analysis"]
        theta = a["theta_deg"]
        tan = a["tan_theta"]
        where = run_cell(r) + "; profiles: %d windows of the steady stretch" % len(a["windows_used"])
        ar, av, sr, phi = a["A_bag_rheology"], a["A_bag_velocity"], a["shear_ratio"], a["phi_bulk"]
        off = abs(ar["value"] - av["value"]) / math.hypot(ar["error"], av["error"])
        rows.append(("Bagnold rheology γ̇ = A √σ_xz in the bulk at H = 40, θ = %g° (Model L3; Figs. 4, 17, 18; plot: docs/results/L3-H40/h40.png)" % theta,
                     "one A from profile and rheology at each θ",
                     "A from σ_xz(γ̇): %s; from the v_x(z) fit: %s; bulk φ = %s" % (value(ar), value(av), value(phi, 4)),
                     where, "agrees: the two A within %.1f combined σ" % off if off <= 2 else
                     "differs: the two A %.1f combined σ apart" % off))
        syy = a["syy_over_szz"]
        k = a["kinetic_share"]
        rows.append(("Stress at H = 40, θ = %g° (Model L3): σ_xz/σ_zz = tan θ, σ_yy 15–20 %% below σ_zz, "
                     "kinetic share about 1 %%, Mohr angle 2φ → asin(tan θ) in the bulk (Figs. 13–15)" % theta,
                     "tan θ = %.4f; 15–20 %%; about 1 %%; asin(tan θ) = %.2f°" % (tan, math.degrees(math.asin(tan))),
                     "σ_xz/σ_zz = %s; σ_yy %.1f %% below σ_zz; kinetic σ_zz share %.2g %%; 2φ bulk %s°, "
                     "surface layer δ = %s d" % (value(sr, 4), 100 * (1 - syy["value"]), 100 * k["zz"]["value"],
                                                 value(a["stress_angle"]["bulk_deg"]), value(a["stress_angle"]["delta"])),
                     where, "σ_xz/σ_zz %s; σ_yy %s; kinetic share %s" % (
                         "agrees" if abs(sr["value"] - tan) <= max(3 * sr["error"], 0.01 * tan) else "differs",
                         "agrees" if 0.15 <= 1 - syy["value"] <= 0.20 else
                         "%.1f %% below σ_zz, just outside 15–20 %%" % (100 * (1 - syy["value"])),
                         ("small: %.2g %% against the paper's about 1 %%" if k["zz"]["value"] < 0.03 else
                          "%.2g %%, larger than the paper's about 1 %%") % (100 * k["zz"]["value"]))))
    return rows


def fit_line(points):
    """Weighted least squares of y = a + b x over (x, y, err): a, b, their covariance, and the
    chi-square per degree of freedom (None with two points, where the line cannot be tested)."""
    w = [1.0 / e ** 2 for _, _, e in points]
    sw = sum(w)
    sx = sum(wi * x for wi, (x, _, _) in zip(w, points))
    sy = sum(wi * y for wi, (_, y, _) in zip(w, points))
    sxx = sum(wi * x * x for wi, (x, _, _) in zip(w, points))
    sxy = sum(wi * x * y for wi, (x, y, _) in zip(w, points))
    det = sw * sxx - sx * sx
    a, b = (sxx * sy - sx * sxy) / det, (sw * sxy - sx * sy) / det
    var_a, var_b, cov_ab = sxx / det, sw / det, -sx / det
    dof = len(points) - 2
    chi2 = sum(((y - a - b * x) / e) ** 2 for x, y, e in points) / dof if dof > 0 else None
    return a, b, var_a, var_b, cov_ab, chi2


def line_at(fit, x):
    """A fit_line line's value at x, with its error from the fit's covariance."""
    a, b, var_a, var_b, cov_ab, _ = fit
    return a + b * x, math.sqrt(var_a + var_b * x * x + 2 * cov_ab * x)


def zero_of_two(points):
    """Where the straight line through the first two (x, y) points reaches y = 0."""
    (x1, y1), (x2, y2) = points[:2]
    return x1 - y1 * (x2 - x1) / (y2 - y1)


H40_ANGLES = (20.0, 22.0, 24.0)  # the paper's H = 40 angles (Figs. 4, 17)


def rows_h40_trends(runs, theta_stop):
    """The θ dependence across the steady H = 40 angles (docs/results/L3-H40/): A_Bag(θ) → 0 and
    φ(θ) → φ_max at θ_r, and the surface layer's width δ. theta_stop: the tallest down-scan's
    bracket (lower, upper] on θ_stop, from rows_stop, or None."""
    steady = sorted((r for r in runs if r["steady"].startswith("steady")), key=lambda r: r["analysis"]["theta_deg"])
    if len(steady) < 2:
        return []
    thetas = [r["analysis"]["theta_deg"] for r in steady]
    where = "; ".join("`%s` (%g°, %s)" % (r["dir"], r["analysis"]["theta_deg"], r["steady"]) for r in steady)
    missing = [t for t in H40_ANGLES if all(abs(t - x) > 1e-9 for x in thetas)]
    caveat = "" if len(steady) > 2 else "; two angles only"
    if missing:
        caveat += " (the paper's %s not steady here: docs/results/L3-H40/README.md)" % ", ".join("%g°" % t for t in missing)
    line_caveat = caveat.replace("two angles only", "two angles only, so the line itself is not tested")
    rows = []
    if theta_stop:
        lo, hi = theta_stop
        bracket = "θ_stop(H = 40) in (%g°, %g°]" % (lo, hi)
    # A_Bag(θ): the line through the steady angles, and where it reaches zero; and the approach from
    # the two lowest angles, which the curvature at higher angles cannot pull away
    pts = [(r["analysis"]["theta_deg"], r["analysis"]["A_bag_rheology"]["value"], r["analysis"]["A_bag_rheology"]["error"])
           for r in steady]
    a, b, va, vb, cab, chi2 = fit_line(pts)
    zero = -a / b
    # d(zero) = -da/b + a db/b^2, widened by the scatter about the line when it exceeds the errors
    zero_err = math.sqrt(va / b ** 2 + vb * a ** 2 / b ** 4 - 2 * cab * a / b ** 3) * math.sqrt(max(chi2 or 1, 1))
    local = zero_of_two([(t, v) for t, v, _ in pts])
    cell = "A from σ_xz(γ̇): %s; the line through them reaches zero at θ = %.2f ± %.2f°%s; from the two lowest angles, at %.2f°" % (
        ", ".join("%s at %g°" % (value(r["analysis"]["A_bag_rheology"]), r["analysis"]["theta_deg"]) for r in steady),
        zero, zero_err, "" if chi2 is None else " (χ²/dof = %.2g: A is not linear in θ)" % chi2 if chi2 > 4 else
        " (χ²/dof = %.2g)" % chi2, local)
    if theta_stop:
        inside = lo - 2 * zero_err <= zero <= hi + 2 * zero_err
        near = lo - (hi - lo) <= local <= hi + (hi - lo)
        verdict = ("agrees: A's approach from the two lowest angles reaches zero at %.2f°, at %s" % (local, bracket)
                   if near else "differs: A's approach from the two lowest angles reaches zero at %.2f°, away from %s" % (
                       local, bracket)) + ("; the line through all of them %s" % ("too" if inside else "misses it"))
    else:
        verdict = "no measured θ_r to compare with"
    rows.append(("A_Bag(θ) → 0 continuously at θ_r in 3D (Model L3, H = 40; Fig. 18; plot: docs/results/L3-H40/h40.png)",
                 "A → 0 at θ_r ≈ 19.4°", cell, where, verdict + line_caveat))
    # φ(θ): the line, read at the measured θ_r (the bracket's middle, its half-width as an error)
    pts = [(r["analysis"]["theta_deg"], r["analysis"]["phi_bulk"]["value"], r["analysis"]["phi_bulk"]["error"])
           for r in steady]
    fit = fit_line(pts)
    b, vb, chi2 = fit[1], fit[3], fit[5]
    cell = "φ = %s; slope %.4f ± %.4f per degree%s" % (
        ", ".join("%s at %g°" % (value(r["analysis"]["phi_bulk"], 4), r["analysis"]["theta_deg"]) for r in steady),
        b, math.sqrt(vb), "" if chi2 is None else " (χ²/dof = %.2g)" % chi2)
    if theta_stop:
        t = 0.5 * (lo + hi)
        phi, phi_err = line_at(fit, t)
        phi_err = math.hypot(phi_err, b * 0.5 * (hi - lo))
        cell += "; at θ_stop(H = 40) = %.2f ± %.2f°: φ_max = %.3f ± %.3f" % (t, 0.5 * (hi - lo), phi, phi_err)
        off = abs(phi - 0.590) / math.hypot(phi_err, 0.005)
        verdict = ("agrees, %.1f combined σ off" if off <= 2 else "differs, %.1f combined σ off") % off
    else:
        verdict = "no measured θ_r to read the line at"
    rows.append(("φ(θ) in the bulk, linear in θ, reaching φ_max = 0.590(5) at θ_r (Model L3, H = 40; Fig. 12; plot: docs/results/L3-H40/h40.png)",
                 "φ_max = 0.590(5)", cell, where, verdict + line_caveat))
    # δ(θ): the width of the surface layer of 2φ(z) grows slightly towards θ_r
    deltas = [(r["analysis"]["theta_deg"], r["analysis"]["stress_angle"]["delta"]) for r in steady]
    low, high = deltas[0][1], deltas[-1][1]
    gap = (low["value"] - high["value"]) / math.hypot(low["error"], high["error"])
    cell = "δ = %s; 2φ in the bulk %s against asin(tan θ) %s" % (
        ", ".join("%s d at %g°" % (value(d), t) for t, d in deltas),
        ", ".join("%s°" % value(r["analysis"]["stress_angle"]["bulk_deg"]) for r in steady),
        ", ".join("%.2f°" % math.degrees(math.asin(r["analysis"]["tan_theta"])) for r in steady))
    verdict = ("agrees: δ is larger at %g° than at %g° by %.1f combined σ" % (thetas[0], thetas[-1], gap) if gap >= 2 else
               "differs: δ is smaller at %g° than at %g° by %.1f combined σ" % (thetas[0], thetas[-1], -gap) if gap <= -2 else
               "no change of δ resolved between %g° and %g° (%.1f combined σ)" % (thetas[0], thetas[-1], gap))
    # χ(θ): small, and neither monotonic nor of one sign (the paper's Fig. 16, across its models)
    chis = [(r["analysis"]["theta_deg"], r["analysis"]["chi"]) for r in steady]
    signs = {1 if c["value"] > 2 * c["error"] else -1 if c["value"] < -2 * c["error"] else 0 for _, c in chis}
    steps = [(b["value"] - a["value"]) / math.hypot(a["error"], b["error"]) for (_, a), (_, b) in zip(chis, chis[1:])]
    rising, falling = any(x > 2 for x in steps), any(x < -2 for x in steps)
    largest = max(abs(c["value"]) for _, c in chis)
    shape = ("not monotonic: it rises and falls between neighbouring angles beyond 2σ" if rising and falling else
             "monotonic over these angles, where the paper's is not (a turn may lie outside them)" if len(chis) > 2
             else "two angles cannot show a turn")
    sign = ("of both signs beyond 2σ" if {1, -1} <= signs else "of one sign or zero within 2σ")
    agreement = ("agrees" if largest < 0.05 and {1, -1} <= signs and rising and falling else
                 "partly agrees" if largest < 0.05 else "differs")
    rows.append(("χ(θ) = (σ_zz − σ_xx)/σ_zz small, neither monotonic in θ nor of one sign (Model L3, H = 40; Fig. 16)",
                 "small, strongly θ-dependent, neither monotonic nor of one sign (no values in the text)",
                 "χ = " + ", ".join("%s at %g°" % (value(c, 2), t) for t, c in chis), where,
                 "%s: small (|χ| ≤ %.2g); %s; %s%s" % (agreement, largest, sign, shape, caveat)))
    rows.append(("Mohr angle 2φ(z) and the surface layer's width δ (Model L3, H = 40; Figs. 13, 14)",
                 "δ grows slightly towards θ_r; 1.3–2.2 d (Model H3, H = 40, 20–26°)",
                 cell, where, verdict + caveat))
    return rows


def rows_rheology_2d(runs):
    """Model L2's bulk rheology and stress at one H from the steady down-scan cases that sampled
    profiles (docs/results/L2-stop/, L2-rheology/): one row, every steady angle of that H in it."""
    # steady over the longest window judged, or over a shorter one (near-steady: named so in the row)
    judged = {r["dir"]: judged_windows(os.path.join(ROOT, r["dir"])) for r in runs}
    steady = sorted((r for r in runs if any(v == "steady" for v, _ in judged[r["dir"]].values())),
                    key=lambda r: r["analysis"]["theta_deg"])
    if not steady:
        return []
    # the tallest pile steady at two angles or more (the claim is about two angles), else the tallest
    count = collections.Counter(r["analysis"]["pile_H"] for r in steady)
    H = max((h for h in count if count[h] >= 2), default=max(count))
    steady = [r for r in steady if r["analysis"]["pile_H"] == H]
    cells, verdicts = [], []
    for r in steady:
        a = r["analysis"]
        tan = a["tan_theta"]
        ar, av, sr, k = a["A_bag_rheology"], a["A_bag_velocity"], a["shear_ratio"], a["kinetic_share"]
        angle = a["stress_angle"]
        mohr = ("2φ bulk %s° against asin(tan θ) = %.2f°, surface %s°, δ = %s d" % (
            value(angle["bulk_deg"]), math.degrees(math.asin(tan)), value(angle["surface_deg"]), value(angle["delta"]))
            if not angle.get("delta_at_scan_edge") else
            "2φ: no exponential approach to a bulk value found (the fitted δ at the scan's edge)")
        cells.append("%g° (%d profile windows): A from σ_xz(γ̇) %s, from the v_x(z) fit %s; σ_xz/σ_zz = %s against "
                     "tan θ = %.4f; χ = %s; kinetic share of σ_zz %s %%; %s" % (
                         a["theta_deg"], len(a["windows_used"]), value(ar), value(av), value(sr, 4), tan, value(a["chi"]),
                         value({"value": 100 * k["zz"]["value"], "error": 100 * k["zz"]["error"]}), mohr))
        a_gap = abs(ar["value"] - av["value"]) / ar["value"]
        verdicts.append("%g°: σ_xz/σ_zz %s; one A %s; kinetic share %s" % (
            a["theta_deg"], "agrees" if abs(sr["value"] - tan) <= max(3 * sr["error"], 0.01 * tan) else "differs",
            "within %.0f %%" % (100 * a_gap) if a_gap <= 0.03 else "differs: the two A %.0f %% apart" % (100 * a_gap),
            ("%.1f %%, larger than the paper's about 1 %%" if k["zz"]["value"] >= 0.02 else "%.1f %%, as the paper's")
            % (100 * k["zz"]["value"])))
    where = "; ".join(run_cell(r) + ("" if r["steady"].startswith("steady") else
                                     " (near-steady: %s)" % ", ".join("%s with W = %g" % (v, w) for w, (v, _) in
                                                                      sorted(judged[r["dir"]].items())))
                      for r in steady)
    verdict = "; ".join(verdicts)
    if len(steady) < 2:
        verdict += "; one angle so far (the second in progress)"
    return [("2D bulk rheology at one H and two angles: Bagnold profile, σ_xz/σ_zz = tan θ, χ, the kinetic share "
             "(about 1 %%), the Mohr angle 2φ(z) and its approach at the surface (Model L2, H = %g)" % H,
             "kinetic share about 1 %", "; ".join(cells), where, verdict)]


def rows_2d_trends(runs, scans):
    """Model L2 near θ_r at the tallest down-scan that both sampled profiles and stopped: φ(θ) over
    the flowing cases the scene's own trend test calls steady, read at the bracket on θ_stop (φ_max),
    and A_Bag at the lowest flowing angle (the paper: a finite jump at θ_r in 2D)."""
    by_height = {}
    for r in runs:
        if r["summary"].get("regime") == "steady":  # the scene's window (steady.window)
            by_height.setdefault(r["analysis"]["pile_H"], []).append(r)
    heights = [H for H in sorted(by_height) if H in scans and all(stop_bracket(scans[H])) and len(by_height[H]) >= 2]
    if not heights:
        return []
    H = heights[-1]
    flowing = sorted(by_height[H], key=lambda r: r["analysis"]["theta_deg"])
    flowed, stopped = stop_bracket(scans[H])
    lo, hi = stopped["theta"], flowed["theta"]
    where = "; ".join("`%s` (%g°, over the scene's window: steady; longest window judged: %s)" % (
        r["dir"], r["analysis"]["theta_deg"], r["steady"]) for r in flowing) + "; stopped: `%s`" % stopped["dir"]
    slowing = [r for r in flowing if not r["steady"].startswith("steady")]
    caveat = ("; %d of the %d flows still drift over the longest window judged, so their values may still change" % (
        len(slowing), len(flowing)) if slowing else "")
    pts = [(r["analysis"]["theta_deg"], r["analysis"]["phi_bulk"]["value"], r["analysis"]["phi_bulk"]["error"])
           for r in flowing]
    fit = fit_line(pts)
    b, vb, chi2 = fit[1], fit[3], fit[5]
    widen = math.sqrt(max(chi2 or 1, 1))  # scatter beyond the block errors: widen by it
    t = 0.5 * (lo + hi)
    phi, phi_err = line_at(fit, t)
    phi_err = math.hypot(phi_err, b * 0.5 * (hi - lo)) * widen
    off = abs(phi - 0.815) / math.hypot(phi_err, 0.005)
    at_paper, at_paper_err = line_at(fit, 17.8)
    at_paper_err *= widen
    paper_off = abs(at_paper - 0.815) / math.hypot(at_paper_err, 0.005)
    phi_note = "; read at the paper's θ_r = 17.8° the line gives %.3f ± %.3f (%.1f combined σ from 0.815)%s" % (
        at_paper, at_paper_err, paper_off, caveat)
    own = "at θ_stop(H = %g) = %.2f ± %.2f°: φ_max = %.3f ± %.3f" % (H, t, 0.5 * (hi - lo), phi, phi_err)
    agreement = lambda sigmas: ("agrees" if sigmas <= 2 else "differs") + ", %.1f combined σ off" % sigmas
    # the measured θ_r is the tallest bracketed pile's stop (the θ_r row); read the line there first
    H_r = tallest_bracketed(scans)
    if H_r is not None and H_r != H:
        flowed_r, stopped_r = stop_bracket(scans[H_r])
        r_lo, r_hi = stopped_r["theta"], flowed_r["theta"]
        t_r = 0.5 * (r_lo + r_hi)
        phi_r, phi_r_err = line_at(fit, t_r)
        phi_r_err = math.hypot(phi_r_err, b * 0.5 * (r_hi - r_lo)) * widen
        off_r = abs(phi_r - 0.815) / math.hypot(phi_r_err, 0.005)
        reading = ("at the measured θ_r, θ_stop(H = %g) = %.2f ± %.2f° (the θ_r row): φ_max = %.3f ± %.3f; %s" % (
            H_r, t_r, 0.5 * (r_hi - r_lo), phi_r, phi_r_err, own))
        verdict = agreement(off_r) + " (read at this pile's own stop: %.1f combined σ off)" % off + phi_note
    else:
        reading = own
        verdict = agreement(off) + phi_note
    rows = [("φ_max in 2D from φ(θ) in the bulk, read at the measured θ_r, independently of it (Model L2, H = %g)" % H,
             "φ_max = 0.815(5)",
             "φ = %s; slope %.4f ± %.4f per degree%s; %s" % (
                 ", ".join("%s at %g°" % (value(r["analysis"]["phi_bulk"], 4), r["analysis"]["theta_deg"]) for r in flowing),
                 b, math.sqrt(vb), "" if chi2 is None else " (χ²/dof = %.2g)" % chi2, reading),
             where, verdict)]
    # A near the stop: extrapolated to zero from the two lowest flowing angles (the approach, not a
    # line through every angle, which the curvature at higher angles would pull away)
    t1, t2 = flowing[0]["analysis"]["theta_deg"], flowing[1]["analysis"]["theta_deg"]
    zero = zero_of_two([(r["analysis"]["theta_deg"], r["analysis"]["A_bag_rheology"]["value"]) for r in flowing])
    jump = zero < lo - (hi - lo)
    rows.append(("A_Bag jumps to zero at θ_r in 2D, where 3D's goes continuously (Model L2, H = %g; Fig. 18)" % H,
                 "a finite jump in 2D",
                 "A from σ_xz(γ̇): %s; from the two lowest angles it would reach zero at %.2f°; the pile stops in "
                 "(%g°, %g°]" % (", ".join("%s at %g°" % (value(r["analysis"]["A_bag_rheology"]), r["analysis"]["theta_deg"])
                                           for r in flowing), zero, lo, hi),
                 where, ("agrees: A's approach from the two lowest angles would reach zero %.2f° below where the pile "
                         "stops, so A jumps" % (lo - zero)) if jump else
                 ("differs: A falls towards zero continuously, reaching it (extrapolated from %g° and %g°) at %.2f°, "
                  "where the pile stops" % (t1, t2, zero)) + caveat))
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


SENSITIVITY = [  # (folder, claim, the paper's ratio, which KE is divided by which)
    ("unbounded_ut", "KE with u_t truncated against u_t unbounded (the cap on F_t kept), Model L2", 0.82, True),
    ("kt_2_3", "KE with k_t/k_n = 2/3 against 2/7; density and stress unchanged (2D here)", 1.10, False),
    ("gamma_t_1", "KE with γ_t = γ_n against γ_t = 0; other quantities unchanged (2D here)", 0.92, False),
]


def ke_blocks(run_dir, start, block):
    """Kinetic energy per moving grain in blocks of `block` time units from `start` on (whole blocks only)."""
    import csv
    import gzip
    moving = float(summary_txt(os.path.join(run_dir, "summary.txt"))["moving_grains"])
    sums = {}
    with gzip.open(os.path.join(run_dir, "thermo.csv.gz"), "rt", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    end = float(rows[-1]["time"])
    for r in rows:
        t = float(r["time"])
        k = int((t - start) // block)
        if t >= start and start + (k + 1) * block <= end + 1e-9:
            sums.setdefault(k, []).append((float(r["ke_trans"]) + float(r["ke_rot"])) / moving)
    return [sum(v) / len(v) for _, v in sorted(sums.items())]


def speedup_and_threshold(run_dir, skip=10.0):
    """How fast v = sqrt(2 KE per moving grain) grew over a case's hold (a line fitted from `skip`
    time units after its start), and the growth `unstable` asks for there: tolerance of the KE's
    mean per window is, for KE = v^2 / 2, an acceleration of v of tolerance v / (2 W) at the end."""
    import csv
    import gzip
    moving = float(summary_txt(os.path.join(run_dir, "summary.txt"))["moving_grains"])
    scene = open(os.path.join(run_dir, "config.resolved.toml"), encoding="utf-8").read()
    steady = scene[scene.index("[steady]"):]
    window = float(re.search(r"^window = (\S+)", steady, re.M).group(1))
    tolerance = float(re.search(r"^tolerance = (\S+)", steady, re.M).group(1))
    with gzip.open(os.path.join(run_dir, "thermo.csv.gz"), "rt", encoding="utf-8") as f:
        rows = [(float(r["time"]), math.sqrt(2 * (float(r["ke_trans"]) + float(r["ke_rot"])) / moving))
                for r in csv.DictReader(f)]
    held = [(t, v) for t, v in rows if t >= rows[0][0] + skip]
    mt = sum(t for t, _ in held) / len(held)
    mv = sum(v for _, v in held) / len(held)
    slope = sum((t - mt) * (v - mv) for t, v in held) / sum((t - mt) ** 2 for t, _ in held)
    return slope, tolerance * rows[-1][1] / (2 * window), tolerance


def mean_error(values):
    n = len(values)
    m = sum(values) / n
    return m, math.sqrt(sum((v - m) ** 2 for v in values) / (n - 1) / n)


def ke_ratio(ref, run, inverse, start, block):
    """The variant's mean kinetic energy per grain over the reference's (or the inverse), with the
    block errors combined, and the block count."""
    k_ref, e_ref = mean_error(ke_blocks(os.path.join(ROOT, ref["dir"]), start, block))
    blocks = ke_blocks(os.path.join(ROOT, run["dir"]), start, block)
    k_var, e_var = mean_error(blocks)
    num, den = (k_ref, k_var) if inverse else (k_var, k_ref)
    return num / den, num / den * math.hypot(e_ref / k_ref, e_var / k_var), k_var, k_ref, len(blocks)


TWO_SIGMA = math.erfc(2 / math.sqrt(2))  # 0.0455: the two-sided probability beyond 2σ


def chi2_survival(x, dof):
    """P(χ² > x) for an integer number of degrees of freedom (the regularized upper incomplete
    gamma function Q(dof/2, x/2), summed in closed form)."""
    half = x / 2
    if dof % 2 == 0:
        return math.exp(-half) * sum(half ** i / math.factorial(i) for i in range(dof // 2))
    return math.erfc(math.sqrt(half)) + math.exp(-half) * sum(
        half ** (i - 0.5) / math.gamma(i + 0.5) for i in range(1, (dof + 1) // 2))


SENSITIVITY_STARTS = ("L2-sensitivity", "L2-sensitivity/rep2", "L2-sensitivity/rep3")  # one folder per start state
ORDINAL = ("first", "second", "third", "fourth", "fifth", "sixth")


def rows_sensitivity(starts, start=100.0, block=50.0):
    """The paper's sensitivity claims: each variant's steady kinetic energy against the reference
    run's from the same starting state, with φ and σ_xz/σ_zz beside it (from the first start).
    `starts`: one list of runs per starting state (the same variants from other flowing states);
    their ratios are combined by their errors, and their scatter says whether the block errors
    hold: if χ² about the mean is as unlikely as two starts more than 2σ apart (p < 0.0455), the
    scatter bounds the error instead."""
    starts = [{r["name"]: r for r in runs} for runs in starts if runs]
    rows = []
    for name, claim, paper, inverse in SENSITIVITY:
        pairs = [(s["reference"], s[name]) for s in starts if "reference" in s and name in s]
        if not pairs:
            rows.append((claim, "≈ %.2f" % paper, "—", "—", "in progress: Model L2, H = 20 at 20°, each variant 1000 time units "
                         "from one flowing state (docs/results/scenes/L2-sensitivity.toml)"))
            continue
        ref, run = pairs[0]
        ratios = [ke_ratio(r, v, inverse, start, block) for r, v in pairs]
        ratio, err, k_var, k_ref, n_blocks = ratios[0]
        detail = "KE per grain %.3g against %.3g, %d blocks of %g time units from t = %g" % (
            k_var, k_ref, n_blocks, block, start)
        where = "; ".join("%s%s; against %s" % ("" if k == 0 else "%s start: " % ORDINAL[k], run_cell(v), run_cell(r))
                          for k, (r, v) in enumerate(pairs))
        consistent = None
        if len(ratios) > 1:
            values, errors = [x[0] for x in ratios], [x[1] for x in ratios]
            weights = [1 / e ** 2 for e in errors]
            ratio = sum(w * v for w, v in zip(weights, values)) / sum(weights)
            err = 1 / math.sqrt(sum(weights))
            dof = len(values) - 1
            chi2 = sum(((v - ratio) / e) ** 2 for v, e in zip(values, errors)) / dof
            p_value = chi2_survival(chi2 * dof, dof)
            consistent = p_value >= TWO_SIGMA  # for two starts: no more than 2σ apart
            if not consistent:  # the block errors miss slow swings: the starts' scatter bounds the error instead
                n = len(values)
                mean = sum(values) / n
                err = max(err, math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1) / n))
            spread = ("%.1f σ apart" % math.sqrt(chi2)) if len(values) == 2 else "χ²/dof = %.1f, p = %.2g" % (chi2, p_value)
            detail = ", ".join("%s start %.3f ± %.3f" % (ORDINAL[k], v, e)
                               for k, (v, e) in enumerate(zip(values, errors))) + " (%s)" % spread
        a, b = run["analysis"], ref["analysis"]
        dphi = a["phi_bulk"]["value"] - b["phi_bulk"]["value"]
        ephi = math.hypot(a["phi_bulk"]["error"] or 0, b["phi_bulk"]["error"] or 0)
        dmu = a["shear_ratio"]["value"] - b["shear_ratio"]["value"]
        emu = math.hypot(a["shear_ratio"]["error"] or 0, b["shear_ratio"]["error"] or 0)
        others = "; bulk φ %+.4f ± %.4f, σ_xz/σ_zz %+.4f ± %.4f%s" % (dphi, ephi, dmu, emu,
                                                                   "" if consistent is None else " (first start)")
        off = abs(ratio - paper) / err
        if abs(ratio - 1) <= 2 * err:
            verdict = ("no effect resolved, as the paper's value allows (%.1f σ away)" if off <= 2 else
                       "differs: no effect resolved (the ratio is within 2σ of 1), the paper's value %.1f σ away") % off
        else:
            verdict = ("agrees (%.1f σ from the paper's value)" if off <= 2 else "differs (%.1f σ from the paper's value)") % off
        if name != "unbounded_ut":
            verdict += "; φ %s, σ_xz/σ_zz %s" % tuple("unchanged within 2σ" if abs(d) <= 2 * e else "changed beyond 2σ"
                                                     for d, e in ((dphi, ephi), (dmu, emu)))
        if consistent is not None:
            verdict += "; the %s starts %s" % ("two" if len(pairs) == 2 else "%d" % len(pairs),
                                               "agree within their block errors" if consistent else
                                               "differ beyond their block errors, so the error is the starts' spread "
                                               "(itself uncertain by about %.0f %% with %d starts)" % (
                                                   100 / math.sqrt(2 * (len(pairs) - 1)), len(pairs)))
        rows.append((claim, "≈ %.2f" % paper, "%.3f ± %.3f (%s)%s" % (ratio, err, detail, others), where, verdict))
    return rows


def rows_failure(folder):
    """The 2D lattice's first failure on a ramp, one cell per case of docs/results/L2-failure: the
    angle where it starts to creep (KE per grain above 1e-5), the angle where it flows (the ramp's
    "flow started" event, KE per grain above 1e-3) and what the pile does at that angle after."""
    import csv
    import gzip
    cells, where = [], []
    for sub in sorted(os.listdir(folder)):
        d = os.path.join(folder, sub)
        if not os.path.isfile(os.path.join(d, "summary.txt")):
            continue
        s = summary_txt(os.path.join(d, "summary.txt"))
        text = open(os.path.join(d, "summary.txt"), encoding="utf-8").read()
        scene = open(os.path.join(d, "config.resolved.toml"), encoding="utf-8").read()
        spacing = float(re.search(r"^spacing = (\S+)", scene, re.M).group(1))
        rate = float(re.search(r"^rate = (\S+)", scene, re.M).group(1))
        settled = re.search(r"^tilt_event: t = (\S+): segment 1 ends", text, re.M)
        flowed = re.search(r"^tilt_event: t = (\S+): theta (\S+) -> \S+ \(flow started\)", text, re.M)
        moving = float(s["moving_grains"])
        creep = None
        with gzip.open(os.path.join(d, "thermo.csv.gz"), "rt", encoding="utf-8") as f:
            for r in csv.DictReader(f):
                if settled and float(r["time"]) > float(settled.group(1)) and \
                        (float(r["ke_trans"]) + float(r["ke_rot"])) / moving > 1e-5:
                    creep = float(r["theta"])
                    break
        after = "%s at t = %.0f (KE per grain %.3g)" % (
            s.get("regime", "?"), float(s.get("final_time", "nan")),
            (float(s["final_ke_trans"]) + float(s["final_ke_rot"])) / moving)
        cells.append("H = %s, spacing %g d, %g°/time unit: creeps from %s, flows at %s°, then %s" % (
            s.get("pile_H", "?"), spacing, rate, "%.2f°" % creep if creep is not None else "—",
            "%.2f" % float(flowed.group(2)) if flowed else "— (no flow)", after))
        where.append("`%s` (commit %s)" % (os.path.relpath(d, ROOT), s.get("commit", "?")))
    return cells, where


def stop_scans(*campaigns):
    """Each height's cases at fixed angles, from every run folder of the named campaigns whose
    summary.txt names its pile height and final angle: {H: [case, ...]}, highest angle first."""
    scans = {}
    for name in campaigns:
        folder = os.path.join(RESULTS, name)
        # a binary built from a tree with uncommitted changes: the README names the commit they became
        readme = open(os.path.join(folder, "README.md"), encoding="utf-8").read()
        built_from = re.search(r"tree of\s+commit ([0-9a-f]{7,40})", readme)
        for sub in sorted(os.listdir(folder)):
            path = os.path.join(folder, sub, "summary.txt")
            if not os.path.isfile(path):
                continue
            s = summary_txt(path)
            if "pile_H" not in s or "final_theta" not in s:
                continue
            scans.setdefault(float(s["pile_H"]), []).append({
                "theta": float(s["final_theta"]), "stopped": s.get("regime") == "no_flow",
                "regime": s.get("regime", "?"), "t": float(s.get("final_time", "nan")),
                "dir": os.path.relpath(os.path.dirname(path), ROOT),
                "commit": built_from.group(1) if built_from and s.get("commit", "").endswith("-modified")
                else s.get("commit", "?")})
    for cases in scans.values():
        cases.sort(key=lambda c: -c["theta"])
    return scans


def stop_bracket(cases):
    """A down-scan's bracket on theta_stop: the highest angle at which the pile stopped and the
    lowest angle above it at which it still flowed (either may be missing while the scan runs)."""
    stopped = [c for c in cases if c["stopped"]]
    first_stop = stopped[0] if stopped else None
    flowing = [c for c in cases if not c["stopped"] and (first_stop is None or c["theta"] > first_stop["theta"])]
    return (flowing[-1] if flowing else None), first_stop


def tallest_bracketed(scans):
    """The tallest height whose down-scan has both a stopped and a flowing case, or None."""
    bracketed = [H for H in sorted(scans) if all(stop_bracket(scans[H]))]
    return bracketed[-1] if bracketed else None


def tallest_bracket(scans):
    """(lower, upper] on θ_stop at the tallest bracketed height, or None."""
    H = tallest_bracketed(scans)
    if H is None:
        return None
    flowed, stopped = stop_bracket(scans[H])
    return stopped["theta"], flowed["theta"]


# the paper's phase diagrams (Fig. 2, Sec. II and III A) and how bagnold's scans of them were run
PHASE_3D = {"model": "L3", "dim": "3D", "theta_r": 19.4, "unstable": 26.0, "paper_unstable_from": "its H = 40 piles",
            "box": "on a 10 × 10 base", "scenes": "L3-stop.toml and L3-H40.toml",
            "plot": "docs/results/L3-stop/fig2.png", "up_from": "24°", "up_dir": "docs/results/L3-up/",
            "xlim": (17.5, 29.5), "ylim": (0, 50)}
PHASE_2D = {"model": "L2", "dim": "2D", "theta_r": 17.8, "unstable": 23.0, "paper_unstable_from": "its H = 100 pile",
            "box": "in an L = 100 d box", "scenes": "L2-stop.toml",
            "plot": "docs/results/L2-stop/fig2.png", "up_from": "flowing down-scan states",
            "up_dir": "docs/results/L2-up/", "xlim": (15.5, 25.5), "ylim": (0, 110)}


def stop_trend_verdict(brackets, theta_r):
    """Whether the brackets on θ_stop(H), [(H, stopped θ, flowing θ, flowing case's end time,
    stopped case's end time)] by rising H, fall with H, as the paper's do, and whether they stay
    above θ_r, which θ_stop(H) should approach from above. A rise whose lower bracket's flowing case
    ran only the scans' shortest hold, while longer holds elsewhere ended in a stop, is named so."""
    rises = ["from H = %g to %g" % (a[0], b[0]) for a, b in zip(brackets, brackets[1:]) if b[1] >= a[2]]
    if rises:
        trend = "differs: rises with H (%s)" % ", ".join(rises)
        shortest = min(x[3] for x in brackets)
        held = ["%g" % x[0] for x in brackets if x[4] > shortest + 1e-6]
        short = ["%g" % a[0] for a, b in zip(brackets, brackets[1:]) if b[1] >= a[2] and a[3] <= shortest + 1e-6]
        if short and held:
            trend += ("; H = %s's lowest flowing angle ran only %.0f time units; held longer, that angle "
                      "stopped at H = %s, so the rise may come from the holds" % (
                          " and ".join(short), shortest, ", ".join(held[:-1]) + " and " + held[-1]
                          if len(held) > 1 else held[0]))
    elif brackets[-1][2] <= brackets[0][1]:
        trend = "falls with H, as the paper's"
    else:
        trend = "no fall with H resolved by the brackets"
    same = ["H = %g and %g share (%g°, %g°]" % (a[0], b[0], b[1], b[2])
            for a, b in zip(brackets, brackets[1:]) if (a[1], a[2]) == (b[1], b[2])]
    if same:
        trend += " (" + "; ".join(same) + ")"
    below = ["%g" % H for H, lo, hi, *_ in brackets if hi < theta_r]
    if below:
        trend += ("; differs from the paper at H = %s, which %s below its θ_r = %g°, where θ_stop(H) "
                  "should lie above it" % (", ".join(below), "stops" if len(below) == 1 else "stop", theta_r))
    return trend


def rows_stop(scans, ups, paper):
    """Fig. 2 for one dimension (paper: PHASE_3D or PHASE_2D): θ_stop(H) from the down-scans and the
    unstable boundary from the up-scans, then θ_r from the tallest bracketed down-scan."""
    cells, open_heights, brackets = [], [], []
    for H in sorted(scans):
        flowed, stopped = stop_bracket(scans[H])
        if flowed and stopped:
            brackets.append((H, stopped["theta"], flowed["theta"], flowed["t"], stopped["t"]))
            cells.append("H = %g: between %g° (stopped at t = %.0f) and %g° (%s to t = %.0f)" % (
                H, stopped["theta"], stopped["t"], flowed["theta"], flowed["regime"], flowed["t"]))
        else:
            open_heights.append("%g" % H)
            cells.append("H = %g: %s" % (H, "flows down to %g° (%s to t = %.0f); lower angles not yet run" % (
                flowed["theta"], flowed["regime"], flowed["t"]) if flowed else "stopped at every angle run"))
    every = [c for group in (scans, ups) for cases in group.values() for c in cases]
    runs = "%s in θ %s, one folder per (H, θ): %s (scenes %s, commit %s)" % (
        "down- and up-scans" if ups else "down-scans", paper["box"],
        ", ".join(sorted({os.path.dirname(c["dir"]) for c in every})), paper["scenes"],
        ", ".join(sorted({c["commit"] for c in every})))
    up_cells, above = [], []
    for H in sorted(ups):
        cases = sorted(ups[H], key=lambda c: c["theta"])
        unstable = [c for c in cases if c["regime"] == "unstable"]
        first = unstable[0]["theta"] if unstable else None
        held = [c for c in cases if first is None or c["theta"] < first]
        text = "H = %g: flows without accelerating at %s" % (H, ", ".join("%g° (%s)" % (c["theta"], c["regime"]) for c in held))
        text += "; accelerates at %g°" % first if first is not None else "; no acceleration up to %g°" % cases[-1]["theta"]
        up_cells.append(text)
        if held and held[-1]["theta"] > paper["unstable"]:
            note = ", accelerating at %g°" % first if first is not None else ""
            if first is None:  # is the test's threshold within reach of this pile's flow?
                speedup, needed, tolerance = speedup_and_threshold(os.path.join(ROOT, cases[-1]["dir"]))
                if speedup < needed:
                    note = (", where v = √(2 KE) speeds up at %.2g g, under the %.2g g that the test's %g %% growth "
                            "of the KE per window asks of this flow (docs/regimes.md)" % (speedup, needed, 100 * tolerance))
            above.append("H = %g to %g°%s" % (H, held[-1]["theta"], note))
    if up_cells:
        cells.append("up-scans from %s (%s, 250 time units per angle; transient: still changing at the end, but not "
                     "accelerating by docs/regimes.md's test): %s" % (paper["up_from"], paper["up_dir"], "; ".join(up_cells)))
    # a down-scan's first case can accelerate too (it starts above θ_max, or from a colder state)
    accelerating = ["H = %g at %g° (t = %.0f%s)" % (
        H, c["theta"], c["t"], ", the scan's first case, spun up from a cold start" if c is scans[H][0] else "")
        for H in sorted(scans) for c in scans[H] if c["regime"] == "unstable"]
    if accelerating:
        cells.append("accelerating in the down-scans: " + ", ".join(accelerating))
    if above:
        unstable_verdict = "differs: no acceleration above the paper's %g° (%s); the paper's %g° is from %s" % (
            paper["unstable"], "; ".join(above), paper["unstable"], paper["paper_unstable_from"])
        if max(ups) < max(scans):
            unstable_verdict += ", and H = %g is not yet scanned up" % max(scans)
    else:
        unstable_verdict = "in progress" if up_cells else "up-scans not yet run"
    stop_verdict = "; ".join(
        ([stop_trend_verdict(brackets, paper["theta_r"]) if len(brackets) >= 2 else
          "only H = %g bracketed, no trend yet" % brackets[0][0]] if brackets else []) +
        (["H = %s not yet bracketed" % ", ".join(open_heights)] if open_heights else []))
    verdict = "θ_stop: " + stop_verdict + "; unstable boundary: " + unstable_verdict
    rows = [("Fig. 2 in %s: θ_stop(H), where a flowing Model %s pile stops as θ is lowered, and the unstable "
             "boundary, for H = %s (plot: %s)" % (paper["dim"], paper["model"],
                                                  ", ".join("%g" % H for H in sorted(scans)), paper["plot"]),
             "θ_stop falls with H toward θ_r ≈ %g°; unstable above about %g°" % (paper["theta_r"], paper["unstable"]),
             "; ".join(cells), runs, verdict)]
    # θ_r from flow arrest: the tallest pile's bracket (θ_stop(H) comes down to θ_r from above)
    H = tallest_bracketed(scans)
    if H is not None:
        flowed, stopped = stop_bracket(scans[H])
        above = [c for c in scans[H] if not c["stopped"] and c["theta"] > flowed["theta"]]
        caveat = "" if flowed["regime"] == "steady" else (
            "; the %g° pile was still %s at t = %.0f, so if it stops the bracket becomes (%g°, %s]" % (
                flowed["theta"], "changing" if flowed["regime"] == "transient" else flowed["regime"], flowed["t"],
                flowed["theta"], "%g°" % min(c["theta"] for c in above) if above else "?"))
        if H < max(scans):
            caveat += "; the taller piles (H = %s) not yet bracketed" % ", ".join("%g" % h for h in sorted(scans) if h > H)
        judged = [(c, steady_evidence(os.path.join(ROOT, c["dir"]))) for c in scans[H] if not c["stopped"]]
        judged = [(c, e) for c, e in judged if e != "no judgement stored"]
        drifting = [c for c, e in judged if not e.startswith("steady")]
        if drifting:
            caveat += ("; of the flowing cases judged over longer windows, %s still drift%s over the longest "
                       "(judge-window*.txt): their holds may be too short, and θ_stop may lie higher" % (
                           ", ".join("%g°" % c["theta"] for c in sorted(drifting, key=lambda c: c["theta"])),
                           "s" if len(drifting) == 1 else ""))
        r = paper["theta_r"]
        rows.append(("θ_r from where flow stops at large H (the tallest down-scan's θ_stop), Model %s" % paper["model"],
                     "θ_r ≈ %g°" % r, "θ_stop(H = %g) in (%g°, %g°]" % (H, stopped["theta"], flowed["theta"]),
                     "`%s` and `%s`" % (stopped["dir"], flowed["dir"]),
                     ("consistent: the bracket lies %.1f–%.1f° above %g°, as θ_stop(H) nears θ_r from above" % (
                         stopped["theta"] - r, flowed["theta"] - r, r) if stopped["theta"] >= r - 0.3
                      else "differs: the pile stops %.1f–%.1f° below the paper's θ_r, where θ_stop(H) should lie above it" % (
                          r - flowed["theta"], r - stopped["theta"])) + caveat))
    return rows


def pyplot():
    """matplotlib's pyplot, or None. Debian's python3-matplotlib lives under /usr/bin/python3: another
    python3 on PATH re-runs the script there."""
    try:
        import matplotlib
    except ImportError:
        if sys.executable != "/usr/bin/python3" and os.path.exists("/usr/bin/python3"):
            os.execv("/usr/bin/python3", ["/usr/bin/python3"] + sys.argv)
        return None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def save(fig, path):
    fig.tight_layout()
    fig.savefig(os.path.join(ROOT, path), dpi=120)
    print("wrote %s" % path)


def plot_alpha(plt, runs):
    """Fig. 19(b): ⟨v²⟩^½ against H, log-log, the fitted line and the paper's slope 1.52 through
    the same centre."""
    pts = sorted((r["analysis"]["pile_H"], r["analysis"]["v_rms"]["value"], r["analysis"]["v_rms"]["error"] or 0.0)
                 for r in runs if r["analysis"]["v_rms"]["value"])
    if len(pts) < 3:
        return
    alpha, err, _ = fit_power_law(pts)
    mx = sum(math.log(h) for h, _, _ in pts) / len(pts)
    my = sum(math.log(v) for _, v, _ in pts) / len(pts)
    fig, ax = plt.subplots(figsize=(5.5, 4))
    ax.errorbar([p[0] for p in pts], [p[1] for p in pts], yerr=[p[2] for p in pts], fmt="ko", label="bagnold, Model H3, 24°")
    hs = [pts[0][0] * 0.9, pts[-1][0] * 1.1]
    ax.plot(hs, [math.exp(my + alpha * (math.log(h) - mx)) for h in hs], "k-", label="fit: α = %.2f ± %.2f" % (alpha, err))
    ax.plot(hs, [math.exp(my + 1.52 * (math.log(h) - mx)) for h in hs], "k--", label="paper: α = 1.52 ± 0.05")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("H")
    ax.set_ylabel("⟨v²⟩^½")
    ax.legend(fontsize=8)
    save(fig, "docs/results/H3-alpha/alpha.png")


def plot_h40(plt, runs, theta_stop):
    """Figs. 4, 17, 18 and 12 for Model L3 at H = 40: v_x(z) with the Bagnold fit, γ̇ against
    √σ_xz in the bulk, A_Bag(θ) and φ(θ), with the paper's θ_r and φ_max."""
    steady = sorted((r for r in runs if r["steady"].startswith("steady")), key=lambda r: r["analysis"]["theta_deg"])
    if not steady:
        return
    fig, axes = plt.subplots(2, 2, figsize=(10, 7.5))
    (ax_v, ax_r), (ax_a, ax_phi) = axes
    for k, r in enumerate(steady):
        a = r["analysis"]
        with open(os.path.join(ROOT, r["dir"], "profiles.dat"), encoding="utf-8") as f:
            names = next(l for l in f if l.startswith("# height")).lstrip("# ").split()
            prof = [dict(zip(names, map(float, l.split()))) for l in f if l.strip() and not l.startswith("#")]
        prof = [p for p in prof if math.isfinite(p["vx"])]
        h, fitv = a["h"]["value"], a["velocity_fit"]
        lo, hi = a["bulk"]["lo"], a["bulk"]["hi"]
        marker = "osd^v"[k % 5]
        label = "%g°" % a["theta_deg"]
        ax_v.errorbar([p["vx"] for p in prof], [p["height"] for p in prof], xerr=[p["vx_err"] for p in prof],
                      fmt=marker, ms=3, mfc="none", color="C%d" % k, label=label)
        zs = [lo + (hi - lo) * i / 50 for i in range(51)]
        ax_v.plot([fitv["v0"]["value"] + fitv["c"]["value"] * (1 - ((h - z) / h) ** 1.5) for z in zs], zs, "-",
                  color="C%d" % k, lw=1)
        bulk = [p for p in prof if p["in_bulk"] > 0 and p["sxz"] > 0 and math.isfinite(p["shear_rate"])]
        ax_r.plot([math.sqrt(p["sxz"]) for p in bulk], [p["shear_rate"] for p in bulk], marker, ms=3, mfc="none",
                  color="C%d" % k, label=label)
        roots = [0, max(math.sqrt(p["sxz"]) for p in bulk)]
        ax_r.plot(roots, [a["A_bag_rheology"]["value"] * x for x in roots], "-", color="C%d" % k, lw=1)
    ax_v.set_xlabel("v_x")
    ax_v.set_ylabel("z")
    ax_v.set_title("v_x(z), Bagnold fit in the bulk (Fig. 4)")
    ax_v.legend(fontsize=8)
    ax_r.set_xlabel("√σ_xz")
    ax_r.set_ylabel("γ̇")
    ax_r.set_title("bulk rheology, γ̇ = A √σ_xz (Fig. 17)")
    ax_r.legend(fontsize=8)
    thetas = [r["analysis"]["theta_deg"] for r in steady]
    for ax, key, title in ((ax_a, "A_bag_rheology", "A_Bag(θ) (Fig. 18)"), (ax_phi, "phi_bulk", "bulk φ(θ) (Fig. 12)")):
        vals = [r["analysis"][key] for r in steady]
        ax.errorbar(thetas, [v["value"] for v in vals], yerr=[v["error"] or 0 for v in vals], fmt="ks", label="bagnold")
        if len(steady) >= 2:
            a0, b0, *_ = fit_line([(t, v["value"], v["error"]) for t, v in zip(thetas, vals)])
            ts = [min(thetas + [19.4]) - 0.5, max(thetas) + 0.5]
            ax.plot(ts, [a0 + b0 * t for t in ts], "k-", lw=1, label="line through bagnold's angles")
        ax.axvline(19.4, color="k", ls="--", lw=1, label="paper: θ_r ≈ 19.4°")
        if theta_stop:
            ax.axvspan(theta_stop[0], theta_stop[1], color="0.85", label="bagnold: θ_stop(H = 40)")
        ax.set_xlabel("θ (degrees)")
        ax.set_title(title)
    ax_a.axhline(0, color="k", lw=0.5)
    ax_phi.errorbar([19.4], [0.590], yerr=[0.005], fmt="o", mfc="none", color="k", label="paper: φ_max = 0.590(5) at θ_r")
    ax_a.legend(fontsize=8)
    ax_phi.legend(fontsize=8)
    fig.suptitle("Model L3, H = 40, 10 × 10 base (docs/results/L3-H40/)")
    save(fig, "docs/results/L3-H40/h40.png")


def plot_phase_diagram(plt, scans, ups, paper):
    """Fig. 2(b) as the paper draws it: H against θ, filled circles for steady flow, open ones for
    no flow; runs still changing when they ended are grey. The paper's θ_r and θ_max from its text
    (Sec. II and III A) as the solid and dashed lines."""
    fig, ax = plt.subplots(figsize=(7, 4))
    styles = {"steady": dict(color="k", mfc="k", label="steady flow"),
              "transient": dict(color="0.5", mfc="0.5", label="still changing at the run's end"),
              "no_flow": dict(color="k", mfc="none", label="no flow"),
              # larger and on top: a down-scan's accelerating case can share its (θ, H) with an up-scan's
              "unstable": dict(color="k", mfc="none", marker="^", ms=10, zorder=3, label="unstable (accelerating)")}
    shown = set()
    for H, cases in list(scans.items()) + list(ups.items()):
        for c in cases:
            kind = c["regime"] if c["regime"] in styles else "transient"
            style = dict(styles[kind])
            label = style.pop("label")
            marker = style.pop("marker", "o")
            style.setdefault("ms", 7)
            ax.plot(c["theta"], H, marker, label=None if kind in shown else label, **style)
            shown.add(kind)
    ax.axvline(paper["theta_r"], color="k", ls="-", lw=1, label="paper: θ_r ≈ %g°" % paper["theta_r"])
    ax.axvline(paper["unstable"], color="k", ls="--", lw=1, label="paper: unstable above %g°" % paper["unstable"])
    ax.set_xlabel("θ (degrees)")
    ax.set_ylabel("H")
    angles = [c["theta"] for cases in list(scans.values()) + list(ups.values()) for c in cases]
    ax.set_xlim(min([paper["xlim"][0]] + [t - 0.5 for t in angles]), max([paper["xlim"][1]] + [t + 0.5 for t in angles]))
    ax.set_ylim(*paper["ylim"])
    ax.set_title("Model %s, %s: %s in θ" % (paper["model"], paper["box"], "down- and up-scans" if ups else "down-scans"))
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1))  # beside the points, not on them
    save(fig, paper["plot"])


STOP_CAMPAIGNS = ("L3-stop", "L3-H40")  # the H = 40 runs at 24, 22, 20° head its down-scan
UP_CAMPAIGN = "L3-up"
STOP_CAMPAIGN_2D = "L2-stop"
UP_CAMPAIGN_2D = "L2-up"
RHEOLOGY_CAMPAIGN_2D = "L2-rheology"  # longer holds of down-scan cases

H40_TRENDS_PENDING = [  # until two H = 40 angles are steady
    ("A_Bag(θ) → 0 continuously at θ_r in 3D (Model L3, H = 40; Fig. 18)", "A → 0 at θ_r ≈ 19.4°",
     "needs steady H = 40 flows at two angles or more (docs/results/L3-H40/)"),
    ("φ(θ) in the bulk, linear in θ, reaching φ_max = 0.590(5) at θ_r (Model L3, H = 40; Fig. 12)", "φ_max = 0.590(5)",
     "needs steady H = 40 flows at two angles or more (docs/results/L3-H40/)"),
    ("Mohr angle 2φ(z) and the surface layer's width δ (Model L3, H = 40; Figs. 13, 14)",
     "δ grows slightly towards θ_r; 1.3–2.2 d (Model H3, H = 40, 20–26°)",
     "needs steady H = 40 flows at two angles or more (docs/results/L3-H40/)"),
]

UNMEASURED = [
    ("φ_max in 2D from φ(θ) in the bulk, read at the measured θ_r, independently of it (Model L2)", "φ_max = 0.815(5)",
     "needs steady 2D flows with profiles at several θ near θ_r at the tallest H (the H = 40 down-scan samples "
     "profiles from t = 100 of each case: docs/results/scenes/L2-stop.toml)"),
]

FAILURE_CLAIM = ("The 2D lattice's first failure as θ is raised (Model L2)", "θ ≳ 23°, depending on the base")
FAILURE_PLAN = ("ramps at H = 20 and 100, lattice spacing 1.02 d and 1.0 d, 0.5 and 0.1° per time unit "
                "(docs/results/scenes/L2-failure.toml)")


def row_failure():
    folder = os.path.join(RESULTS, "L2-failure")
    cells, where = rows_failure(folder) if os.path.isdir(folder) else ([], [])
    if not cells:
        return FAILURE_CLAIM + ("—", "—", "in progress: " + FAILURE_PLAN)
    # the first flow per lattice spacing: the paper's "≳ 23°, depending on the base" is judged per spacing
    by_spacing = {}
    for c in cells:
        m = re.search(r"H = (\S+), spacing (\S+) d, .*flows at ([0-9.]+)°", c)
        if m:
            by_spacing.setdefault(float(m.group(2)), []).append((float(m.group(1)), float(m.group(3))))
    if not by_spacing:
        verdict = "no case flowed"
    else:
        parts = []
        for spacing, flows in sorted(by_spacing.items()):
            angles = [a for _, a in flows]
            span = "%.2f°" % angles[0] if len(angles) == 1 else "%.2f–%.2f°" % (min(angles), max(angles))
            parts.append("spacing %g d: %s, first flow at %s" % (
                spacing, "agrees (none more than 0.5° below 23°)" if min(angles) >= 22.5 else "differs", span))
        verdict = "; ".join(parts)
    verdict += " (the cases compared, and why earlier runs failed lower: docs/results/L2-failure/README.md)"
    if len(cells) < 6:
        verdict += "; in progress, %d of 6 cases" % len(cells)
    return FAILURE_CLAIM + ("; ".join(cells), "; ".join(where), verdict)


def build():
    lines = ["# The paper's results from bagnold's own runs", "",
             "Generated by `scripts/results_table.py` from the artifacts under `docs/results/`; do not edit by hand.",
             "Paper: Silbert et al., Phys. Rev. E 64, 051302 (2001). Each run names its folder (resolved scene,",
             "summary.txt, thermo.csv.gz, `bagnold analyze`'s summary.json, `bagnold judge`'s verdicts), its",
             "scene, height, moving grains, steps and commit, and its steady-state evidence by the trend test",
             "(docs/regimes.md) over the longest window judged. Errors are block errors over the profile windows",
             "unless stated; they do not include the slow swings that outlast a window.", "",
             "| claim | paper | bagnold ± error | runs | verdict |", "| --- | --- | --- | --- | --- |"]
    rows = rows_h3_alpha(load_campaign("H3-alpha")) + rows_budget(load_campaign("L3-budget"))
    h40 = load_campaign("L3-H40")
    rows += rows_h40(h40) + rows_h40_unsteady(h40)
    scans = stop_scans(*STOP_CAMPAIGNS)
    rows += rows_stop(scans, stop_scans(UP_CAMPAIGN), PHASE_3D)
    trends = rows_h40_trends(h40, tallest_bracket(scans))
    rows += trends or [(claim, paper, "—", "—", status) for claim, paper, status in H40_TRENDS_PENDING]
    rows += rows_sensitivity([load_campaign(name) for name in SENSITIVITY_STARTS if os.path.isdir(os.path.join(RESULTS, name))])
    scans_2d = stop_scans(STOP_CAMPAIGN_2D)
    rows += rows_stop(scans_2d, stop_scans(UP_CAMPAIGN_2D), PHASE_2D)
    l2_stop = load_campaign(STOP_CAMPAIGN_2D)
    rows += rows_rheology_2d(l2_stop + load_campaign(RHEOLOGY_CAMPAIGN_2D))
    trends_2d = rows_2d_trends(l2_stop, scans_2d)
    rows += trends_2d
    rows.append(row_failure())
    for row in rows:
        lines.append("| " + " | ".join(row) + " |")
    for claim, paper, status in UNMEASURED:
        if claim.startswith("φ_max in 2D") and trends_2d:
            continue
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
    plt = pyplot()
    if plt is None:
        print("matplotlib not found (Debian: apt-get install python3-matplotlib): the plots are not drawn")
        return 0
    scans = stop_scans(*STOP_CAMPAIGNS)
    plot_phase_diagram(plt, scans, stop_scans(UP_CAMPAIGN), PHASE_3D)
    plot_phase_diagram(plt, stop_scans(STOP_CAMPAIGN_2D), stop_scans(UP_CAMPAIGN_2D), PHASE_2D)
    plot_alpha(plt, load_campaign("H3-alpha"))
    plot_h40(plt, load_campaign("L3-H40"), tallest_bracket(scans))
    return 0


if __name__ == "__main__":
    sys.exit(main())
