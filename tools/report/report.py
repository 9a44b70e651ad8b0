#!/usr/bin/python3
"""Paper-style report of the six contouring runs (Dao & Ahn 2022, Fig. 5-11).

Reads case{1,2}_{proposed,smoc,esoc}.{csv,json} as written by
`excavator_sim --case N --controller K -o DIR` and writes, per case N:
  case{N}_errors.png       task-frame errors against their prescribed bounds, tip path (Fig. 5 / 9)
  case{N}_disturbance.png  lumped disturbance vs the SMO / ESO estimates (Fig. 6 / 10)
  case{N}_velocity.png     joint velocity vs the observers' estimates (Fig. 7 / 11)
  case{N}_control.png      control signal u (desired cylinder force) and spool command (Fig. 8)
plus results.md: a metrics table and the paper's claims checked against these runs.
With --sweeps DIR ... (folders excavator_sweep.py wrote), results.md also gets each sweep's
table and its figure, copied as robustness_<sweep>.png.
Needs Debian's python3-numpy and python3-matplotlib (run with /usr/bin/python3).
Exit code 2 when an input file or column is missing or unreadable.
"""
import argparse
import csv
import json
import math
import os
import shutil
import sys

import numpy as np
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

CASES = (1, 2)
CONTROLLERS = ("proposed", "smoc", "esoc")
LABEL = {"proposed": "proposed (SMO)", "smoc": "SMOC (SMO)", "esoc": "ESOC (ESO)"}
COLOR = {"proposed": "tab:red", "smoc": "tab:blue", "esoc": "tab:green"}
# Proposed (usually the smallest curve) is drawn on top, ESOC (usually the largest) underneath.
STYLE = {k: {"color": COLOR[k], "zorder": 2.3 - 0.1 * i} for i, k in enumerate(CONTROLLERS)}
TRUTH = "black"
QDHAT = "$\\hat{\\dot q}$"
JOINTS = ("boom", "arm", "bucket")
DPI = 130
J3 = ("1", "2", "3")
COLUMNS = (["t_s", "x_m", "y_m", "x_ref_m", "y_ref_m", "eps_n_m", "eps_t_m", "eps_phi_rad",
            "b_n_m", "b_t_m", "b_phi_rad"]
           + [f"{p}{j}{s}" for p, s in (("qd", "_rad_s"), ("qd", "_hat_rad_s"), ("d", "_hat_rad_s2"),
                                        ("d", "_rad_s2"), ("u", "_N"), ("spool_cmd", ""))
              for j in J3])
KEYS = ("max_abs_eps_n", "max_abs_eps_t", "max_abs_eps_phi", "rms_eps_n", "steady_max_abs_eps_n",
        "steady_window_s", "bound_violations_n", "bound_violations_t", "bound_violations_phi",
        "d_hat_rise_time_90", "d_hat_step_times_s", "rms_velocity_estimate_error",
        "max_abs_cylinder_force", "max_abs_spool", "saturated_cycles", "spool_total_variation_per_s",
        "spool_power_above_20hz", "spool_saturated_share", "cylinder_force_ripple", "wall_s")


class InputError(Exception):
    pass


sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "sweep"))
import excavator_sweep  # noqa: E402  (the sweep's own table: one definition of its columns)


def load_csv(path):
    """Columns of one run as {name: array}; only the header is checked by name."""
    try:
        with open(path, newline="") as f:
            header = next(csv.reader(f), None)
        if not header:
            raise InputError(f"{path}: empty file")
        missing = [c for c in COLUMNS if c not in header]
        if missing:
            raise InputError(f"{path}: missing column(s) {', '.join(missing)}")
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except OSError as e:
        raise InputError(f"cannot read {path}: {e.strerror}")
    except ValueError as e:
        raise InputError(f"{path}: not a numeric table: {e}")
    if data.shape[0] < 2 or data.shape[1] != len(header):
        raise InputError(f"{path}: {data.shape[0]} rows of {data.shape[1]} fields, header has {len(header)}")
    return {name: data[:, i] for i, name in enumerate(header)}


def load_json(path):
    try:
        with open(path) as f:
            s = json.load(f)
    except OSError as e:
        raise InputError(f"cannot read {path}: {e.strerror}")
    except ValueError as e:
        raise InputError(f"{path}: not JSON: {e}")
    if not isinstance(s, dict):
        raise InputError(f"{path}: not a JSON object")
    missing = [k for k in KEYS if k not in s]
    if missing:
        raise InputError(f"{path}: missing key(s) {', '.join(missing)}")
    return s


def load_all(folder):
    if not os.path.isdir(folder):
        raise InputError(f"{folder}: no such folder")
    names = [f"case{c}_{k}.{ext}" for c in CASES for k in CONTROLLERS for ext in ("csv", "json")]
    absent = [n for n in names if not os.path.isfile(os.path.join(folder, n))]
    if absent:
        raise InputError(f"{folder}: missing run file(s): {', '.join(absent)}")
    runs = {}
    for c in CASES:
        for k in CONTROLLERS:
            base = os.path.join(folder, f"case{c}_{k}")
            runs[c, k] = (load_csv(base + ".csv"), load_json(base + ".json"))
    return runs


def mark_steps(ax, steps):
    for ts in steps:
        ax.axvline(ts, color="0.6", lw=0.8, ls=":", zorder=0)


def error_panel(ax, case_runs, key, bkey, scale, unit, title):
    """One error vs time panel with the dashed +-b(t). The y-limit is set from the errors and the
    final bound, so large initial bounds are cut off rather than squashing the errors."""
    d0 = case_runs[CONTROLLERS[0]][0]
    t, b = d0["t_s"], d0[bkey] * scale
    ax.plot(t, b, color="0.5", ls="--", lw=1.2, label="±b(t)")
    ax.plot(t, -b, color="0.5", ls="--", lw=1.2)
    peak = 0.0
    for k in CONTROLLERS:
        d = case_runs[k][0]
        e = d[key] * scale
        ax.plot(d["t_s"], e, **STYLE[k], lw=0.9, label=LABEL[k])
        peak = max(peak, float(np.nanmax(np.abs(e))))
    lim = 1.3 * max(peak, float(b[-1]))
    ax.set_ylim(-lim, lim)
    ax.set_xlim(t[0], t[-1])
    mark_steps(ax, case_runs[CONTROLLERS[0]][1]["d_hat_step_times_s"])
    ax.set(xlabel="t (s)", ylabel=unit, title=title)
    ax.grid(alpha=0.3)


def path_panel(ax, case_runs):
    """Tip path in y vs x at a common scale for both axes (so a straight contour looks straight),
    with an inset magnifying the normal deviation eps_n (mm) against x."""
    d0 = case_runs[CONTROLLERS[0]][0]
    xr, yr = d0["x_ref_m"], d0["y_ref_m"]
    ax.plot(xr, yr, color=TRUTH, lw=2.5, label="desired", zorder=1)
    for k in CONTROLLERS:
        d = case_runs[k][0]
        ax.plot(d["x_m"], d["y_m"], lw=1.0, label=LABEL[k], **STYLE[k])
    half = 0.6 * max(np.ptp(xr), np.ptp(yr))
    xc, yc = 0.5 * (xr.min() + xr.max()), 0.5 * (yr.min() + yr.max())
    ax.set_xlim(xc - half, xc + half)
    ax.set_ylim(yc - half, yc + half)
    ax.set(xlabel="x (m)", ylabel="y (m)", title="(d) contour: tip path")
    ax.grid(alpha=0.3)
    # Put the inset into a corner the line does not cross.
    dx, dy = xr[-1] - xr[0], yr[-1] - yr[0]
    if abs(dy) < 0.2 * abs(dx):
        box = [0.1, 0.62, 0.85, 0.3]
    elif dx * dy > 0:
        box = [0.1, 0.62, 0.5, 0.3]
    else:
        box = [0.45, 0.62, 0.5, 0.3]
    ins = ax.inset_axes(box)
    for k in CONTROLLERS:
        d = case_runs[k][0]
        ins.plot(d["x_m"], d["eps_n_m"] * 1e3, lw=0.6, **STYLE[k])
    ins.axhline(0, color=TRUTH, lw=1, zorder=1)
    ins.set_title("normal deviation ε_n (mm) vs x (m)", fontsize=8, pad=2)
    ins.tick_params(labelsize=7)
    ins.grid(alpha=0.3)


def fig_errors(case, case_runs, path):
    fig, axs = plt.subplots(2, 2, figsize=(12, 8))
    error_panel(axs[0, 0], case_runs, "eps_n_m", "b_n_m", 1e3, "ε_n (mm)", "(a) contouring error ε_n")
    error_panel(axs[0, 1], case_runs, "eps_t_m", "b_t_m", 1e3, "ε_t (mm)", "(b) tangential error ε_t")
    error_panel(axs[1, 0], case_runs, "eps_phi_rad", "b_phi_rad", 1e3, "ε_φ (mrad)",
                "(c) orientation error ε_φ")
    path_panel(axs[1, 1], case_runs)
    finish(fig, f"Case {case}: task-frame errors and contour", path)


def finish(fig, title, path):
    """Title, one legend for the whole figure under it (the curves fill the axes, so a legend
    inside would hide data), save."""
    seen = {}
    for ax in fig.axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            seen.setdefault(lab, h)
    fig.suptitle(title, y=0.995)
    fig.legend(seen.values(), seen.keys(), loc="upper center", ncol=len(seen), fontsize=9,
               bbox_to_anchor=(0.5, 0.97), frameon=False)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def three_by_two(case, case_runs, path, title, left, right, widths=(1, 1)):
    """3 joint rows; left(ax, j) and right(ax, j) draw one panel each."""
    fig, axs = plt.subplots(3, 2, figsize=(13, 9), gridspec_kw={"width_ratios": widths})
    t = case_runs[CONTROLLERS[0]][0]["t_s"]
    for j in range(3):
        left(axs[j, 0], j)
        for ax in axs[j]:
            ax.set_xlim(t[0], t[-1])  # a zoom panel sets its own
        right(axs[j, 1], j)
        for ax in axs[j]:
            ax.grid(alpha=0.3)
    for ax in axs[2]:
        ax.set_xlabel("t (s)")
    finish(fig, f"Case {case}: {title}", path)


def fig_disturbance(case, case_runs, path):
    steps = case_runs[CONTROLLERS[0]][1]["d_hat_step_times_s"]
    t_zoom = steps[-1] if steps else None

    def curves(ax, j, sl=slice(None)):
        d0 = case_runs[CONTROLLERS[0]][0]
        ax.plot(d0["t_s"][sl], d0[f"d{j + 1}_rad_s2"][sl], color=TRUTH, lw=1.4, zorder=3,
                label="true d")
        for k in CONTROLLERS:
            d = case_runs[k][0]
            # The SMO estimates are noisy: draw the smooth ESO estimate over them, not under.
            st = dict(STYLE[k], zorder=2.5) if k == "esoc" else STYLE[k]
            ax.plot(d["t_s"][sl], d[f"d{j + 1}_hat_rad_s2"][sl], lw=0.8, label=LABEL[k], **st)

    def left(ax, j):
        curves(ax, j)
        mark_steps(ax, steps)
        ax.set(ylabel=f"$d_{j + 1}$ (rad/s²)", title=f"{JOINTS[j]}: lumped disturbance")

    def right(ax, j):
        if t_zoom is None:
            ax.set_axis_off()
            return
        t = case_runs[CONTROLLERS[0]][0]["t_s"]
        sl = (t >= t_zoom - 0.06) & (t <= t_zoom + 0.06)
        curves(ax, j, sl)
        ax.set_xlim(t_zoom - 0.06, t_zoom + 0.06)
        ax.set_title(f"zoom ±60 ms at t = {t_zoom:g} s", fontsize=10)

    three_by_two(case, case_runs, path, "lumped disturbance and its estimates", left, right, (3, 1))


def layered(ax, case_runs, signal, labelled=True, **kw):
    """One curve per controller, the roughest (largest sample-to-sample spread, e.g. chattering)
    drawn underneath so the smoother ones are not hidden by it."""
    ys = {k: signal(case_runs[k][0]) for k in CONTROLLERS}
    rank = sorted(CONTROLLERS, key=lambda k: -float(np.std(np.diff(ys[k]))))
    for k in CONTROLLERS:
        ax.plot(case_runs[k][0]["t_s"], ys[k], color=COLOR[k], zorder=2 + 0.1 * rank.index(k),
                label=LABEL[k] if labelled else "_nolegend_", **kw)


def fig_velocity(case, case_runs, path):
    def left(ax, j):
        d0 = case_runs[CONTROLLERS[0]][0]
        ax.plot(d0["t_s"], d0[f"qd{j + 1}_rad_s"], color=TRUTH, lw=1.4, zorder=3, label="true $\\dot q$")
        for k in CONTROLLERS:
            d = case_runs[k][0]
            ax.plot(d["t_s"], d[f"qd{j + 1}_hat_rad_s"], **STYLE[k], lw=0.8, label=LABEL[k])
        ax.set(ylabel=f"$\\dot q_{j + 1}$ (rad/s)", title=f"{JOINTS[j]}: joint velocity")

    def right(ax, j):
        layered(ax, case_runs, lambda d: d[f"qd{j + 1}_hat_rad_s"] - d[f"qd{j + 1}_rad_s"], lw=0.7)
        ax.set(ylabel=QDHAT + " − $\\dot q$ (rad/s)", title=f"{JOINTS[j]}: estimation error")

    three_by_two(case, case_runs, path, "joint velocity and its estimates", left, right)


def smooth(y, n=20):
    """Centred n-sample moving mean (edges use the samples that exist)."""
    k = np.ones(n)
    return np.convolve(y, k, "same") / np.convolve(np.ones_like(y), k, "same")


def fig_control(case, case_runs, path):
    # u and the spool command chatter at the 1 kHz sample rate; the raw signal is drawn faint and
    # a 20 ms moving mean solid, so the transient levels of the three controllers can be compared.
    def panel(ax, col, scale):
        layered(ax, case_runs, lambda d: d[col] * scale, False, lw=0.5, alpha=0.35)
        for k in CONTROLLERS:
            d = case_runs[k][0]
            ax.plot(d["t_s"], smooth(d[col] * scale), lw=1.1, zorder=3, label=LABEL[k], color=COLOR[k])

    def left(ax, j):
        panel(ax, f"u{j + 1}_N", 1e-3)
        ax.set(ylabel=f"$u_{j + 1}$ (kN)", title=f"{JOINTS[j]}: control signal u (desired cylinder force)")

    def right(ax, j):
        panel(ax, f"spool_cmd{j + 1}", 1.0)
        ax.set_ylim(-1.1, 1.1)
        ax.set(ylabel="spool command (-)", title=f"{JOINTS[j]}: spool command")

    three_by_two(case, case_runs, path, "control signal and spool command (faint: raw 1 kHz samples, "
                 "solid: 20 ms moving mean)", left, right)


def steady_d_rms(data, summary):
    """Per-joint rms of d_hat - d over the steady window (rad/s^2)."""
    t0, t1 = summary["steady_window_s"]
    m = (data["t_s"] >= t0) & (data["t_s"] <= t1)
    return [float(np.sqrt(np.mean((data[f"d{j}_hat_rad_s2"][m] - data[f"d{j}_rad_s2"][m]) ** 2)))
            for j in J3]


def triple(values, spec):
    """Per-joint values as 'boom / arm / bucket'."""
    return " / ".join(format(v, spec) for v in values)


def mm(x):
    return f"{1e3 * x:.3f}"


def max_u(data):
    return max(float(np.max(np.abs(data[f"u{j}_N"]))) for j in J3)


def rise(v):
    return math.inf if v is None else float(v)


def fmt_rise(lst):
    return ", ".join("not reached" if v is None else f"{1e3 * v:.0f}" for v in lst) or "-"


def claims(runs):
    """Rows of (claim, [cell per case], [holds per case]); every verdict is computed here."""
    def s(c, k):
        return runs[c, k][1]

    def viol(c, k, *axes):
        return sum(int(s(c, k)[f"bound_violations_{a}"]) for a in axes)

    def c1(c):
        v = [viol(c, k, "n") for k in CONTROLLERS]
        return " / ".join(map(str, v)) + " n-violations (P / S / E)", v[0] == 0 and v[1] == 0 and v[2] > 0

    def c2(c):
        tp = [f"{viol(c, k, 't')}+{viol(c, k, 'phi')}" for k in CONTROLLERS]
        ok = (viol(c, "proposed", "t", "phi") == 0 and viol(c, "smoc", "t", "phi") > 0
              and viol(c, "esoc", "t", "phi") > 0)
        return " / ".join(tp) + " t+φ violations (P / S / E)", ok

    def c3(c):
        v = [1e3 * s(c, k)["max_abs_eps_n"] for k in CONTROLLERS]
        return " / ".join(f"{x:.3f}" for x in v) + " mm max \\|ε_n\\| (P / S / E)", v[0] <= min(v[1:])

    def c4(c):
        p = max(map(rise, s(c, "proposed")["d_hat_rise_time_90"]), default=math.inf)
        e = min(map(rise, s(c, "esoc")["d_hat_rise_time_90"]), default=math.inf)
        f = (lambda x: "not reached" if math.isinf(x) else f"{1e3 * x:.0f} ms")
        return f"SMO worst {f(p)} vs ESO best {f(e)}", p < e

    def c5(c):
        smo, eso = (steady_d_rms(*runs[c, k]) for k in ("proposed", "esoc"))
        txt = (f"Σ rms(d̂−d) SMO {sum(smo):.2f} vs ESO {sum(eso):.2f} rad/s² "
               f"(per joint {', '.join(f'{x:.2f}' for x in smo)} vs {', '.join(f'{x:.2f}' for x in eso)})")
        return txt, sum(eso) < sum(smo)

    def c6(c):
        # The verdict uses the summary's max_abs_cylinder_force (the true hydraulic force); the
        # commanded u from the CSV is shown beside it because it can rank differently.
        v = [s(c, k)["max_abs_cylinder_force"] / 1e3 for k in CONTROLLERS]
        u = [max_u(runs[c, k][0]) / 1e3 for k in CONTROLLERS]
        return (" / ".join(f"{x:.2f}" for x in v) + " kN max \\|f_cyl\\| (P / S / E; u from CSV: "
                + " / ".join(f"{x:.2f}" for x in u) + " kN)", v[2] > max(v[:2]))

    rows = (("Proposed and SMOC keep ε_n within its bound; ESOC does not", c1),
            ("Only the proposed keeps ε_t and ε_φ within their bounds", c2),
            ("Proposed has the best contour (smallest max \\|ε_n\\|)", c3),
            ("SMO estimates abrupt disturbances faster than the ESO", c4),
            ("ESO has the better steady-state disturbance estimate", c5),
            ("ESOC's control signal is highest in the transients", c6))
    out = []
    for text, fn in rows:
        cells = [fn(c) for c in CASES]
        out.append((text, [x[0] for x in cells], [x[1] for x in cells]))
    return out


def verdict(holds):
    if all(holds):
        return "yes"
    if not any(holds):
        return "no"
    return " ".join(f"case {c}: {'yes' if h else 'no'}," for c, h in zip(CASES, holds)).rstrip(",")


def write_markdown(path, runs, claim_rows, figures, sweep_lines=()):
    lines = ["# Contouring runs: results", "",
             "P = proposed, S = SMOC, E = ESOC. Errors are the true task-frame errors; a violation is a "
             "sample with \\|ε_i\\| ≥ b_i(t). max \\|f_cyl\\| is the summary's max_abs_cylinder_force (true "
             "hydraulic force); max \\|u\\| is the commanded force from the CSV.", "", "## Metrics", "",
             "| case | controller | max \\|ε_n\\| (mm) | rms ε_n (mm) | steady max \\|ε_n\\| (mm) "
             "| max \\|ε_t\\| (mm) | max \\|ε_φ\\| (mrad) | violations n / t / φ | d̂ 90 % rise per step (ms) "
             "| rms q̇ est. error (rad/s) | max \\|f_cyl\\| (kN) | max \\|u\\| (kN) | max \\|spool\\| "
             "| saturated cycles | spool travel per s (boom / arm / bucket) | spool rms above 20 Hz "
             "| f_cyl ripple above 20 Hz (N) | wall (s) |",
             "|" + "---|" * 18]
    for c in CASES:
        for k in CONTROLLERS:
            s = runs[c, k][1]
            w = s["steady_window_s"]
            lines.append(
                f"| {c} | {k} | {mm(s['max_abs_eps_n'])} | {mm(s['rms_eps_n'])} "
                f"| {mm(s['steady_max_abs_eps_n'])} ({w[0]:g}-{w[1]:g} s) | {mm(s['max_abs_eps_t'])} "
                f"| {1e3 * s['max_abs_eps_phi']:.2f} | {s['bound_violations_n']} / {s['bound_violations_t']} / "
                f"{s['bound_violations_phi']} | {fmt_rise(s['d_hat_rise_time_90'])} "
                f"| {s['rms_velocity_estimate_error']:.4f} | {s['max_abs_cylinder_force'] / 1e3:.2f} "
                f"| {max_u(runs[c, k][0]) / 1e3:.2f} "
                f"| {s['max_abs_spool']:.3f} | {s['saturated_cycles']} | {triple(s['spool_total_variation_per_s'], '.1f')} "
                f"| {triple([math.sqrt(p) for p in s['spool_power_above_20hz']], '.3f')} "
                f"| {triple(s['cylinder_force_ripple'], '.0f')} | {s['wall_s']:.3f} |")
    lines += ["", "## The paper's claims vs this run", "",
              "| claim | case 1 result | case 2 result | holds? |", "|---|---|---|---|"]
    for text, cells, holds in claim_rows:
        lines.append(f"| {text} | " + " | ".join(cells) + f" | {verdict(holds)} |")
    lines += ["", "Figures: " + ", ".join(f"`{f}`" for f in figures), ""]
    lines += sweep_lines
    with open(path, "w") as f:
        f.write("\n".join(lines))


def robustness(sweep_dirs, output, written):
    """results.md's sweep section: each sweep's table (from its runs.csv) and figure."""
    if not sweep_dirs:
        return []
    lines = ["## Robustness sweeps", "",
             "Each sweep (docs/robustness.md) runs the controllers on many plants the firmware does not know; a "
             "run keeps every bound when no sample reaches it. The figures show max \\|ε_i\\| / b_i(t) per run "
             "against 1, the bound.", ""]
    for d in sweep_dirs:
        name = os.path.basename(os.path.normpath(d))
        rows = excavator_sweep.read_runs_csv(os.path.join(d, "runs.csv"))
        if not rows:
            raise ValueError(f"{d}/runs.csv has no runs")
        keep = sum(r["keeps_every_bound"] for r in rows)
        png = os.path.join(output, f"robustness_{name}.png")
        shutil.copyfile(os.path.join(d, "errors.png"), png)
        written.append(png)
        lines += [f"### {name}: {len(rows)} runs, {keep} keep every bound", ""]
        lines += excavator_sweep.summary_table(rows)
        lines += ["", f"![{name}]({os.path.basename(png)})", ""]
    return lines


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", default="out/runs",
                    help="folder with the six runs' CSV and JSON (default: out/runs)")
    ap.add_argument("--output", default="out/report",
                    help="folder for the PNGs and results.md (default: out/report)")
    ap.add_argument("--sweeps", nargs="*", default=[], metavar="DIR",
                    help="sweep folders (excavator_sweep.py -o DIR): their tables and figures join the report")
    a = ap.parse_args()
    try:
        runs = load_all(a.runs)
    except InputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    try:
        os.makedirs(a.output, exist_ok=True)
    except OSError as e:
        print(f"error: cannot create {a.output}: {e.strerror}", file=sys.stderr)
        return 2
    plt.rcParams.update({"font.size": 10, "axes.titlesize": 11})
    written = []
    for c in CASES:
        case_runs = {k: runs[c, k] for k in CONTROLLERS}
        for name, fn in (("errors", fig_errors), ("disturbance", fig_disturbance),
                         ("velocity", fig_velocity), ("control", fig_control)):
            path = os.path.join(a.output, f"case{c}_{name}.png")
            fn(c, case_runs, path)
            written.append(path)
    rows = claims(runs)
    try:
        sweep_lines = robustness(a.sweeps, a.output, written)
    except (OSError, KeyError, ValueError) as e:
        print(f"error: --sweeps: {e}", file=sys.stderr)
        return 2
    md = os.path.join(a.output, "results.md")
    write_markdown(md, runs, rows, [os.path.basename(p) for p in written if p.endswith(".png")], sweep_lines)
    written.append(md)

    for c in CASES:
        for k in CONTROLLERS:
            s = runs[c, k][1]
            print(f"case {c} {k:8s}: max|eps_n| {mm(s['max_abs_eps_n'])} mm, violations n/t/phi "
                  f"{s['bound_violations_n']}/{s['bound_violations_t']}/{s['bound_violations_phi']}, "
                  f"max|f_cyl| {s['max_abs_cylinder_force'] / 1e3:.2f} kN, "
                  f"max|u| {max_u(runs[c, k][0]) / 1e3:.2f} kN")
    print("claims:")
    for text, cells, holds in rows:
        print(f"  [{verdict(holds)}] {text}".replace("\\", ""))
        for c, cell in zip(CASES, cells):
            print(f"      case {c}: {cell}".replace("\\", ""))
    print("wrote:")
    for p in written:
        print(f"  {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
