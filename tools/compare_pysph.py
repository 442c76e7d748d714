"""Evaluator of tools/compare_pysph (run by it with the PySPH venv's Python).

Reads the run list written by the shell script (one line per run: case, code, wall seconds,
output folder), evaluates every final state of both codes with ONE set of reference
solutions and measures (Python transcriptions of jetsph's, checked against jetsph's own
numbers), prints one Markdown table and writes it, a CSV and a log-log plot of error against
wall time to the output folder.

* sod: L1(rho) over |x| < 0.4 against Toro's exact Riemann solution (ch. 4).
* sedov: |r_s / r_exact - 1|, r_s the half-height radius of the density binned in radial bins
  of one mean particle spacing (src/validation/sedov.rs `measured_shock_radius`), r_exact =
  xi0 (E t^2 / rho0)^(1/4) with xi0 from the similarity ODEs integrated as in
  src/validation/sedov.rs (`Sedov::new`).
* tg: |lambda / 4 nu k^2 - 1| with lambda = ln(KE(0) / KE(t)) / t (src/study.rs, `decay_rate`).

usage: python compare_pysph.py ROWS OUTDIR THREADS SOD_SCHEME TG_SCHEME
"""
import json
import math
import os
import re
import sys

import numpy as np

# ---------------------------------------------------------------- Sod (Toro ch. 4)
G = 1.4
L, R = (1.0, 0.0, 1.0), (0.125, 0.0, 0.1)  # (rho, u, p)


def f_k(p, w):
    rho, u, pk = w
    a = math.sqrt(G * pk / rho)
    if p > pk:  # shock (Toro 4.6)
        A, B = 2.0 / ((G + 1) * rho), (G - 1) / (G + 1) * pk
        q = math.sqrt(A / (p + B))
        return (p - pk) * q, q * (1 - 0.5 * (p - pk) / (B + p))
    r = p / pk  # rarefaction (Toro 4.7)
    return (2 * a / (G - 1) * (r ** ((G - 1) / (2 * G)) - 1),
            r ** (-(G + 1) / (2 * G)) / (rho * a))


def star():
    p = 0.5 * (L[2] + R[2])
    for _ in range(100):
        fl, dl = f_k(p, L)
        fr, dr = f_k(p, R)
        dp = (fl + fr + R[1] - L[1]) / (dl + dr)
        p = max(p - dp, 1e-12)
        if abs(dp) < 1e-15 * p:
            break
    u = 0.5 * (L[1] + R[1]) + 0.5 * (f_k(p, R)[0] - f_k(p, L)[0])
    return p, u


PS, US = star()


def exact_rho(xi):
    """Toro's sampling (section 4.5) for the Sod states: left rarefaction, right shock."""
    rl, ul, pl = L
    rr, ur, pr = R
    al = math.sqrt(G * pl / rl)
    ar = math.sqrt(G * pr / rr)
    if xi <= US:
        head, a_star = ul - al, al * (PS / pl) ** ((G - 1) / (2 * G))
        if xi <= head:
            return rl
        if xi >= US - a_star:
            return rl * (PS / pl) ** (1 / G)
        c = 2 / (G + 1) + (G - 1) / ((G + 1) * al) * (ul - xi)
        return rl * c ** (2 / (G - 1))
    s = ur + ar * math.sqrt((G + 1) / (2 * G) * PS / pr + (G - 1) / (2 * G))
    if xi >= s:
        return rr
    q = (G - 1) / (G + 1)
    return rr * (PS / pr + q) / (q * PS / pr + 1)


def sod_l1(x, rho, t):
    m = np.abs(x) < 0.4
    ex = np.array([exact_rho(v / t) for v in x[m]])
    return float(np.mean(np.abs(rho[m] - ex)))


# ---------------------------------------------------------------- Sedov (src/validation/sedov.rs)
def sedov_xi0(dim, gamma, steps=20_000):
    """xi0 of the Sedov-Taylor blast: RK4 inward from the strong shock, energy integral by the
    trapezoidal rule plus the centre cell (a line-by-line transcription of `Sedov::new`)."""
    nu = float(dim)
    a = 2.0 / (nu + 2.0)
    ca = (a - 1.0) / a

    def rhs(lam, y):
        u, r, p = y
        w = u - lam
        c2 = gamma * p / r
        geo = (nu - 1.0) * u / lam
        aa = -ca * u
        bb = -2.0 * ca * p
        du = (aa * w - bb / r + c2 * geo) / (w * w - c2)
        dr = (-geo * r - r * du) / w
        dp = bb / w + gamma * p * dr / r
        return (du, dr, dp)

    g1 = gamma + 1.0
    y = [2.0 / g1, g1 / (gamma - 1.0), 2.0 / g1]
    h = 1.0 / steps
    lam = [1.0]
    prof = [tuple(y)]
    for k in range(steps - 1):
        lv = 1.0 - k * h
        k1 = rhs(lv, y)
        k2 = rhs(lv - 0.5 * h, [y[i] - 0.5 * h * k1[i] for i in range(3)])
        k3 = rhs(lv - 0.5 * h, [y[i] - 0.5 * h * k2[i] for i in range(3)])
        k4 = rhs(lv - h, [y[i] - h * k3[i] for i in range(3)])
        for i in range(3):
            y[i] -= h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        y[1] = max(y[1], 0.0)
        lam.append(lv - h)
        prof.append(tuple(y))
    lam.reverse()
    prof.reverse()

    def f(k):
        u, r, p = prof[k]
        return (0.5 * r * u * u + p / (gamma - 1.0)) * lam[k] ** (dim - 1)

    integral = sum(0.5 * (f(k) + f(k - 1)) * (lam[k] - lam[k - 1]) for k in range(1, len(lam)))
    integral += prof[0][2] / (gamma - 1.0) * lam[0] ** dim / nu
    sigma = {1: 2.0, 2: 2.0 * math.pi, 3: 4.0 * math.pi}[dim]
    return (sigma * a * a * integral) ** (-1.0 / (nu + 2.0))


def measured_shock_radius(r, f, ambient, bin_):
    """Transcription of `validation::sedov::measured_shock_radius`."""
    rmax = float(np.max(r))
    nb = int(math.floor(rmax / bin_))
    if nb < 3:
        return None
    k = (r / bin_).astype(np.int64)
    keep = k < nb
    s = np.bincount(k[keep], weights=f[keep], minlength=nb)
    c = np.bincount(k[keep], minlength=nb)
    mean = np.where(c > 0, s / np.maximum(c, 1), np.nan)
    finite = np.where(np.isfinite(mean))[0]
    vals = mean[finite]
    peak = int(finite[len(vals) - 1 - int(np.argmax(vals[::-1]))])  # the last maximum, as max_by
    half = 0.5 * (mean[peak] + ambient)
    for j in range(peak, nb - 1):
        a, b = mean[j], mean[j + 1]
        if a >= half and b < half:
            return (j + 0.5 + (a - half) / (a - b)) * bin_
    return None


XI0 = {}


def sedov_error(x, y, rho, t, e, rho0, gamma, bin_):
    key = (2, round(gamma, 12))
    if key not in XI0:
        XI0[key] = sedov_xi0(2, gamma)
    rs = XI0[key] * (e * t * t / rho0) ** 0.25
    m = measured_shock_radius(np.hypot(x, y), rho, rho0, bin_)
    return abs(m / rs - 1.0), m, rs


# ---------------------------------------------------------------- readers
def pysph_state(d, which=-1):
    from pysph.solver.utils import get_files, load
    files = get_files(d)
    data = load(files[which])
    pa = data["arrays"]["fluid"]
    sd = data["solver_data"]
    return pa, int(sd["count"]), float(sd["t"])


def jet_csv(path):
    return np.genfromtxt(path, delimiter=",", names=True)


def jet_summary(d):
    return json.load(open(os.path.join(d, "summary.json")))


def own_study_error(d):
    """jetsph's own error of the same scene (`jetsph study` on the run's resolved scene)."""
    p = os.path.join(d, "study", "study.csv")
    if not os.path.exists(p):
        return None
    import csv
    rows = list(csv.DictReader(open(p)))
    return float(rows[-1]["error"]) if rows else None


def ke(m, vx, vy):
    return float(np.sum(0.5 * m * (vx * vx + vy * vy)))


def evaluate(case, code, d):
    """(particles, steps, wall from the code itself or None, error, jetsph's own error, note)."""
    if case == "sod":
        if code == "pysph":
            pa, steps, t = pysph_state(d)
            return len(pa.x), steps, None, sod_l1(np.asarray(pa.x), np.asarray(pa.rho), t), None
        s = jet_summary(d)
        a = jet_csv(os.path.join(d, "final.csv"))
        return (s["particles"], s["steps"], s["wall_seconds"],
                sod_l1(a["x"], a["rho"], s["t_end"]), s.get("l1_rho"))
    if case == "sedov":
        if code == "pysph":
            pa0, _, _ = pysph_state(d, 0)
            pa, steps, t = pysph_state(d)
            e0 = float(np.sum(pa0.m * pa0.e))  # the example's heat, 1.0002 (+1e-9 per unit mass)
            n = len(pa.x)
            # ambient density and mean spacing of the example's 104 x 104 lattice (dx = 0.01)
            rho0 = float(np.sum(pa0.m)) / (1.04 * 1.04)
            bin_ = math.sqrt(1.04 * 1.04 / n)
            err, _, _ = sedov_error(np.asarray(pa.x), np.asarray(pa.y), np.asarray(pa.rho), t,
                                    e0, rho0, 5.0 / 3.0, bin_)
            return n, steps, None, err, None
        s = jet_summary(d)
        a = jet_csv(os.path.join(d, "final.csv"))
        sc = tomllib_load(os.path.join(d, "scene.resolved.toml"))
        gamma = sc["fluids"][0]["eos"]["gamma"]
        v = sc["validation"]
        lo, hi = sc["domain"]["min"], sc["domain"]["max"]
        area = (hi[0] - lo[0]) * (hi[1] - lo[1])
        bin_ = math.sqrt(area / len(a))
        err, _, _ = sedov_error(a["x"] - v["center"][0], a["y"] - v["center"][1], a["rho"],
                                s["t_end"], v["energy"], v["rho0"], gamma, bin_)
        return s["particles"], s["steps"], s["wall_seconds"], err, own_study_error(d)
    if case == "tg":
        if code == "pysph":
            pa0, _, t0 = pysph_state(d, 0)
            pa, steps, t = pysph_state(d)
            re_ = float(re.search(r"--re\s+([0-9.eE+-]+)", open(d + ".cmd").read()).group(1))
            nu = 1.0 / re_  # U = L = 1 in the example
            rate = math.log(ke(pa0.m, pa0.u, pa0.v) / ke(pa.m, pa.u, pa.v)) / (t - t0)
            return len(pa.x), steps, None, abs(rate / (4 * nu * (2 * math.pi) ** 2) - 1), None
        s = jet_summary(d)
        a0 = jet_csv(os.path.join(d, "snapshots", "snap_0000.csv"))
        a = jet_csv(os.path.join(d, "final.csv"))
        sc = tomllib_load(os.path.join(d, "scene.resolved.toml"))
        nu = sc["fluids"][0]["viscosity"]["shear"] / sc["regions"][0]["rho"]
        box = sc["domain"]["max"][0] - sc["domain"]["min"][0]
        rate = math.log(ke(a0["m"], a0["vx"], a0["vy"]) / ke(a["m"], a["vx"], a["vy"])) / s["t_end"]
        exact = 4 * nu * (2 * math.pi / box) ** 2
        return (s["particles"], s["steps"], s["wall_seconds"], abs(rate / exact - 1),
                own_study_error(d))
    raise ValueError(case)


def tomllib_load(p):
    import tomllib
    with open(p, "rb") as fh:
        return tomllib.load(fh)


# ---------------------------------------------------------------- main
def main():
    rows_path, outdir, threads, sod_scheme, tg_scheme = sys.argv[1:6]
    names = {
        "sod": "Sod, L1(ρ)",
        "sedov": "Sedov 2-D, \\|r_s/r_exact − 1\\|",
        "tg": "Taylor–Green, \\|λ/4νk² − 1\\|",
    }
    codes = {"pysph": "PySPH 1.0b2", "jetsph": "jetsph"}
    results = []
    print(f"Sod reference: p* = {PS:.5f}, u* = {US:.5f} (Toro Table 4.2: 0.30313, 0.92745)")
    print(f"Sedov reference: xi0(2-D, gamma 1.4) = {sedov_xi0(2, 1.4):.5f} (jetsph: 1.00402), "
          f"xi0(2-D, gamma 5/3) = {sedov_xi0(2, 5.0 / 3.0):.5f}")
    print()
    print(f"{threads} thread(s); PySPH --openmp (Sod --scheme {sod_scheme}, Sedov its default mpm, "
          f"Taylor-Green --scheme {tg_scheme}); PySPH wall = whole warm process (its own "
          "\"Run took\" in brackets); jetsph wall = its summary.json wall_seconds")
    print()
    head = ("| case, error | code | particles | wall [s] | steps | error | (jetsph's own) |\n"
            "|---|---|---|---|---|---|---|")
    lines = [head]
    for line in open(rows_path):
        case, code, wall, d, *lab = line.split()
        label = codes[code] + (f" ({lab[0].replace('hot', 'hot ')})" if lab else "")
        try:
            n, steps, w, err, own = evaluate(case, code, d)
        except Exception as exc:  # a failed run: say so, keep the table
            lines.append(f"| {names[case]} | {label} | {d} | - | - | failed: {exc} | |")
            continue
        if code == "pysph":
            m = re.search(r"Run took: ([0-9.]+)", open(d + ".log").read())
            w = float(wall)
            ws = f"{w:.2f}" + (f" ({float(m.group(1)):.2f})" if m else "")
        else:
            ws = f"{w:.2f}"
        owns = f"{own:.3e}" if own is not None else ""
        lines.append(f"| {names[case]} | {label} | {n} | {ws} | {steps} | {err:.3e} | {owns} |")
        results.append((case, code, n, w, steps, err, label, own))
    table = "\n".join(lines)
    print(table)
    with open(os.path.join(outdir, "table.md"), "w") as fh:
        fh.write(table + "\n")
    with open(os.path.join(outdir, "table.csv"), "w") as fh:
        fh.write("case,code,particles,wall_seconds,steps,error,label\n")
        for r in results:
            fh.write(",".join(str(v) for v in r[:6]) + f",\"{r[6]}\"\n")
    failures = check_claims(results)
    for f in failures:
        print(f"claim does not hold: {f}")
    plot(results, names, codes, outdir, threads)
    if failures:
        sys.exit(1)


def check_claims(results):
    """The claims docs/accuracy.md makes from this table, as messages for those that fail:
    every jetsph row's error, evaluated here, equals jetsph's own number (the transcriptions
    are faithful, relative 1e-3: the table prints four digits); and at every PySPH Sod point a
    jetsph Sod run has an L1(rho) at most PySPH's in at most a tenth of its wall time."""
    failures = []
    for case, code, n, w, steps, err, label, own in results:
        if code == "jetsph" and own is not None and abs(err - own) > 1e-3 * abs(own):
            failures.append(f"{case} {label} {n}: evaluated {err:.4e}, jetsph's own {own:.4e}")
    sod = [r for r in results if r[0] == "sod"]
    for _, code, n, w, _, err, _, _ in sod:
        if code != "pysph":
            continue
        if not any(r[1] == "jetsph" and r[5] <= err and r[3] <= w / 10 for r in sod):
            failures.append(f"Sod: no jetsph run at L1 <= {err:.3e} in <= {w / 10:.2f} s "
                            f"(PySPH {n} particles)")
    return failures


def plot(results, names, codes, outdir, threads):
    """error_vs_time.png: log-log error against wall time, one series per code and case."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib missing: no plot")
        return
    fig, ax = plt.subplots(figsize=(7, 5))
    marks = {"sod": "o", "sedov": "s", "tg": "^"}
    colours = {"pysph": "tab:red", "jetsph": "tab:blue"}
    for case in ("sod", "sedov", "tg"):
        labels = list(dict.fromkeys(r[6] for r in results if r[0] == case))
        for label in labels:
            sel = [r for r in results if r[0] == case and r[6] == label and r[5] > 0]
            if not sel:
                continue
            code = sel[0][1]
            pts = sorted((r[3], r[5]) for r in sel)
            ax.loglog([p[0] for p in pts], [p[1] for p in pts], marker=marks[case],
                      color=colours[code], linestyle="-" if code == "jetsph" else "--",
                      fillstyle="full" if label == codes[code] or "8x8" in label else "none",
                      label=f"{label}: {names[case].replace(chr(92), '')}")
    ax.set_xlabel("wall time [s]")
    ax.set_ylabel("error")
    ax.set_title(f"jetsph against PySPH 1.0b2 ({threads} thread(s))")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    png = os.path.join(outdir, "error_vs_time.png")
    fig.savefig(png, dpi=120)
    print(f"\nwrote {os.path.join(outdir, 'table.md')}, {os.path.join(outdir, 'table.csv')}, {png}")


if __name__ == "__main__":
    main()
