#!/usr/bin/python3
"""Sweep: many closed-loop runs of excavator_sim from one TOML file, and their statistics.

A sweep file names scenarios x controllers x observers x seeds x variations; each combination is
one run of excavator_sim in its own process (docs/robustness.md describes the file).

  excavator_sweep.py plan SWEEP.toml -o DIR     validate; write DIR/manifest.txt (one shell line
                                                per run) and the variations' machine files
  excavator_sweep.py run SWEEP.toml -o DIR      plan, then run what is not done yet on every core
                                                (-j), with progress and ETA; then collect
  excavator_sweep.py collect SWEEP.toml -o DIR  DIR/runs.csv (a row per run), DIR/summary.md,
                                                DIR/errors.png (max |eps|/b per controller)

Each run keeps its summary (JSON) and log; --keep-csv keeps its per-sample CSV too (about 10 MB
for a 10 s run). Restartable: a run is done when DIR/runs/<id>/ holds its JSON; it is written under
DIR/runs/<id>.partial/ and renamed when complete, so an interrupted sweep resumes where it stopped.
The manifest's lines are plain shell commands that skip a done run, so `parallel < manifest.txt`
(GNU parallel, also across machines with --sshlogin) does the same work as `run`.
Exit code 2 for a bad sweep file or option, 1 when a run fails.
"""
import argparse
import concurrent.futures
import csv
import json
import math
import os
import random
import re
import shlex
import subprocess
import sys
import time
import tomllib

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CONTROLLERS = ("proposed", "smoc", "esoc")
OBSERVERS = ("preset", "smo_filtered", "smo_adaptive", "super_twisting")
ERRORS = ("n", "t", "phi")
# One table for runs.csv: the column and where it comes from (the run's key, its JSON summary's
# key with an index for per-joint arrays, or derived).
COLUMNS = (
    ("id", "run"), ("scenario", "run"), ("controller", "run"), ("observer", "run"), ("variation", "run"),
    ("seed", "run"),
    ("max_abs_eps_n_m", "max_abs_eps_n"), ("max_abs_eps_t_m", "max_abs_eps_t"),
    ("max_abs_eps_phi_rad", "max_abs_eps_phi"), ("rms_eps_n_m", "rms_eps_n"),
    ("bound_violations_n", "bound_violations_n"), ("bound_violations_t", "bound_violations_t"),
    ("bound_violations_phi", "bound_violations_phi"),
    ("max_error_ratio_n", ("max_error_ratio", 0)), ("max_error_ratio_t", ("max_error_ratio", 1)),
    ("max_error_ratio_phi", ("max_error_ratio", 2)),
    ("boom_spool_total_variation_per_s", ("spool_total_variation_per_s", 0)),
    ("spool_saturated_share", "spool_saturated_share"), ("refused_cycles", "refused_cycles"),
    ("end_stop_hit", "end_stop_hit"), ("keeps_every_bound", "derived"),
)
SWEEP_KEYS = {"name", "scenarios", "controllers", "observers", "seeds", "duration_s"}
VARIATION_KEYS = {"name", "machine", "timing"}
RANDOM_KEYS = {"name", "count", "seed", "machine", "timing"}
DELAYS = ("none", "bench", "counts")  # a scenario's [timing].actuation_delay (docs/robustness.md)
DELAY_BINS, DELAY_BIN_MS = 21, 0.1    # [timing].actuation_delay_counts: bins 0-0.1, ... 2.0-2.1 ms
# The machine file's keys a variation may set: what the plant has and the firmware does not
# know. [plant_truth] (the firmware reads the nominal sections), and the sensors' noise.
SENSOR_NOISE = ("encoder_noise_counts", "pressure_noise_MPa")


class SweepError(Exception):
    pass


def number(v, what):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise SweepError(f"{what}: expected a finite number, got {v!r}")
    return float(v)


def name_of(v, what):
    if not isinstance(v, str) or not re.fullmatch(r"[A-Za-z0-9_-]+", v):
        raise SweepError(f"{what}: expected a name of letters, digits, '_' and '-', got {v!r}")
    return v


def unknown_keys(table, allowed, where):
    extra = sorted(set(table) - allowed)
    if extra:
        raise SweepError(f"{where}: unknown key(s) {', '.join(extra)} (allowed: {', '.join(sorted(allowed))})")


def machine_overrides(table, where, allowed):
    if not isinstance(table, dict):
        raise SweepError(f"{where}.machine: expected a table of \"plant_truth.KEY\" = value")
    out = {}
    for k, v in table.items():
        if k not in allowed:
            raise SweepError(f"{where}.machine: '{k}' is not a key a variation may set "
                             f"({', '.join(sorted(allowed))})")
        out[k] = v
    return out


def load_sweep(path, machine_path):
    """The sweep file, validated: every problem names its key."""
    try:
        with open(path, "rb") as f:
            doc = tomllib.load(f)
    except OSError as e:
        raise SweepError(f"{path}: cannot read ({e.strerror})")
    except tomllib.TOMLDecodeError as e:
        raise SweepError(f"{path}: TOML syntax error: {e}")
    try:
        with open(machine_path, "rb") as f:
            m = tomllib.load(f)
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise SweepError(f"machine file {machine_path}: {e}")
    truth = {"plant_truth." + k for k, v in m.get("plant_truth", {}).items() if not isinstance(v, (list, dict))}
    truth |= {"sensors." + k for k in SENSOR_NOISE if k in m.get("sensors", {})}
    unknown_keys(doc, {"sweep", "variation", "random_variation"}, path)
    s = doc.get("sweep")
    if not isinstance(s, dict):
        raise SweepError(f"{path}: needs a [sweep] table")
    unknown_keys(s, SWEEP_KEYS, "[sweep]")
    base = os.path.dirname(os.path.abspath(path))
    sweep = {"name": name_of(s.get("name"), "sweep.name")}
    scen = s.get("scenarios")
    if not isinstance(scen, list) or not scen:
        raise SweepError("sweep.scenarios: expected a list of scenario files")
    sweep["scenarios"] = []
    if len({os.path.basename(str(p)) for p in scen}) != len(scen):
        raise SweepError("sweep.scenarios: each file needs a name of its own (it names the runs)")
    for p in scen:
        if not isinstance(p, str):
            raise SweepError(f"sweep.scenarios: expected file names, got {p!r}")
        full = next((c for c in (os.path.join(base, p), os.path.join(REPO, p)) if os.path.isfile(c)), None)
        if full is None:
            raise SweepError(f"sweep.scenarios: no file '{p}' beside the sweep file or in the repository")
        sweep["scenarios"].append(os.path.abspath(full))
    for key, allowed, default in (("controllers", CONTROLLERS, None), ("observers", OBSERVERS, ["preset"])):
        v = s.get(key, default)
        if not isinstance(v, list) or not v or any(x not in allowed for x in v) or len(set(v)) != len(v):
            raise SweepError(f"sweep.{key}: expected a list of distinct names from {', '.join(allowed)}, got {v!r}")
        sweep[key] = v
    seeds = s.get("seeds")
    if (not isinstance(seeds, list) or not seeds or len(set(seeds)) != len(seeds)
            or any(isinstance(x, bool) or not isinstance(x, int) or not 0 <= x < 1 << 62 for x in seeds)):
        raise SweepError(f"sweep.seeds: expected a list of distinct integers in [0, 2^62), got {seeds!r}")
    sweep["seeds"] = seeds
    sweep["duration_s"] = None
    if "duration_s" in s:
        d = number(s["duration_s"], "sweep.duration_s")
        if not 0.001 <= d <= 3600:
            raise SweepError(f"sweep.duration_s: {d} outside [0.001, 3600]")
        sweep["duration_s"] = d
    variations = []
    default = [] if "random_variation" in doc else [{"name": "nominal"}]
    for i, v in enumerate(doc.get("variation", default)):
        where = f"variation[{i}]"
        unknown_keys(v, VARIATION_KEYS, where)
        variations.append({"name": name_of(v.get("name"), f"{where}.name"),
                           "machine": machine_overrides(v.get("machine", {}), where, truth),
                           "timing": timing_table(v.get("timing"), where)})
        variations[-1]["columns"] = dict(variations[-1]["machine"])
        for k, x in variations[-1]["machine"].items():
            number(x, f"{where}.machine.{k}")
    for i, r in enumerate(doc.get("random_variation", [])):
        variations += random_variations(r, f"random_variation[{i}]", truth)
    names = [v["name"] for v in variations]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise SweepError(f"variation names repeat: {', '.join(dup)}")
    sweep["variations"] = variations
    return sweep


def random_variations(r, where, truth):
    """Monte Carlo: `count` variations, each key drawn uniformly from its [low, high]."""
    unknown_keys(r, RANDOM_KEYS, where)
    name = name_of(r.get("name"), f"{where}.name")
    count, seed = r.get("count"), r.get("seed", 1)
    if isinstance(count, bool) or not isinstance(count, int) or not 1 <= count <= 100000:
        raise SweepError(f"{where}.count: expected an integer in [1, 100000], got {count!r}")
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise SweepError(f"{where}.seed: expected an integer, got {seed!r}")
    ranges = machine_overrides(r.get("machine", {}), where, truth)
    for k, lh in ranges.items():
        if not isinstance(lh, list) or len(lh) != 2 or number(lh[0], k) > number(lh[1], k):
            raise SweepError(f"{where}.machine.{k}: expected [low, high] with low <= high, got {lh!r}")
    timing, drawn = random_timing(r.get("timing"), where)
    rng = random.Random(seed)
    out = []
    for j in range(count):
        v = {"name": f"{name}{j + 1:0{len(str(count))}d}",
             "machine": {k: rng.uniform(float(lo), float(hi)) for k, (lo, hi) in sorted(ranges.items())}}
        # Timing ranges draw after the machine keys: a sweep without them draws what it drew before.
        t = dict(timing) if timing is not None else None
        values = {k: rng.uniform(lo, hi) for k, (lo, hi) in drawn.items()}
        if "actuation_delay_ms" in values:  # one fixed delay per plant, on the plant's 0.1 ms steps
            # A delay in bin b (b to b+1 tenths of a ms) acts at the plant step that ends the bin.
            steps = max(1, min(DELAY_BINS, round(values["actuation_delay_ms"] / DELAY_BIN_MS)))
            values["actuation_delay_ms"] = steps * DELAY_BIN_MS
            t |= {"actuation_delay": "counts",
                  "actuation_delay_counts": [1.0 if i == steps - 1 else 0.0 for i in range(DELAY_BINS)]}
        if "missed_command_probability" in values:
            t["missed_command_probability"] = values["missed_command_probability"]
        v["timing"] = timing_table(t, where) if t is not None else None
        v["columns"] = v["machine"] | {"timing." + k: x for k, x in values.items()}
        out.append(v)
    return out


def random_timing(t, where):
    """A random variation's timing: a table as a variation's, whose missed_command_probability may
    be a range [low, high], and which may draw one fixed delay per plant, actuation_delay_ms =
    [low, high] (in place of actuation_delay). The fixed part (checked) and the ranges."""
    if t is None:
        return None, {}
    if not isinstance(t, dict):
        return timing_table(t, where), {}
    fixed, drawn = dict(t), {}
    for k, lo_hi in (("missed_command_probability", (0.0, 0.5)), ("actuation_delay_ms", (DELAY_BIN_MS, DELAY_BINS * DELAY_BIN_MS))):
        v = fixed.get(k)
        if k == "actuation_delay_ms" or isinstance(v, list):
            if v is None:
                continue
            if (not isinstance(v, list) or len(v) != 2 or not lo_hi[0] <= number(v[0], f"{where}.timing.{k}")
                    <= number(v[1], f"{where}.timing.{k}") <= lo_hi[1]):
                raise SweepError(f"{where}.timing.{k}: expected [low, high] within [{lo_hi[0]:g}, {lo_hi[1]:g}], got {v!r}")
            drawn[k] = (float(v[0]), float(v[1]))
            del fixed[k]
    if "actuation_delay_ms" in drawn and ("actuation_delay" in fixed or "actuation_delay_counts" in fixed):
        raise SweepError(f"{where}.timing: actuation_delay_ms draws the delay; it excludes actuation_delay and its counts")
    return timing_table(fixed, where), drawn


def timing_table(t, where):
    """A variation's [timing] for every scenario it runs, checked as the scenario reader would."""
    if t is None:
        return None
    if not isinstance(t, dict):
        raise SweepError(f"{where}.timing: expected a table like {{ actuation_delay = \"bench\" }}")
    unknown_keys(t, {"actuation_delay", "actuation_delay_counts", "missed_command_probability",
                     "valve_update_every_periods"}, f"{where}.timing")
    if t.get("actuation_delay", "none") not in DELAYS:
        raise SweepError(f"{where}.timing.actuation_delay: expected one of {', '.join(DELAYS)}, got {t['actuation_delay']!r}")
    counts = t.get("actuation_delay_counts")
    if (t.get("actuation_delay") == "counts") != (counts is not None):
        raise SweepError(f"{where}.timing: actuation_delay_counts goes with actuation_delay = \"counts\", and only with it")
    if counts is not None and (not isinstance(counts, list) or len(counts) != DELAY_BINS
                               or any(number(c, f"{where}.timing.actuation_delay_counts") < 0 for c in counts)
                               or sum(counts) <= 0):
        raise SweepError(f"{where}.timing.actuation_delay_counts: expected 21 counts >= 0, not all 0")
    p = number(t.get("missed_command_probability", 0.0), f"{where}.timing.missed_command_probability")
    if not 0.0 <= p <= 0.5:
        raise SweepError(f"{where}.timing.missed_command_probability: {p} outside [0, 0.5]")
    u = t.get("valve_update_every_periods", 1)
    if isinstance(u, bool) or not isinstance(u, int) or not 1 <= u <= 50:
        raise SweepError(f"{where}.timing.valve_update_every_periods: expected a whole number from 1 to 50, got {u!r}")
    return t


def timing_text(t):
    lines = ["", "# [timing] of the sweep's variation", "[timing]"]
    for k, v in t.items():
        value = json.dumps(v) if isinstance(v, str) else (
            "[" + ", ".join(repr(float(x)) for x in v) + "]" if isinstance(v, list) else
            str(v) if isinstance(v, int) and k == "valve_update_every_periods" else repr(float(v)))
        lines.append(f"{k} = {value}")
    return "\n".join(lines) + "\n"


def scenario_text(text, timing):
    """The scenario with its own [timing] table, if any, replaced by the variation's."""
    text = re.sub(r"(?ms)^\[timing\]\s*$.*?(?=^\[|\Z)", "", text)
    return text.rstrip("\n") + "\n" + timing_text(timing)


def machine_text(base_text, overrides, variation):
    """The machine file with the variation's keys replaced (repr: each reads back as the same double)."""
    text = base_text
    for k, v in overrides.items():
        table, key = k.split(".", 1)
        section = re.search(rf"(?ms)^\[{table}\]\s*$(.*?)(?=^\[|\Z)", text)
        if section is None:
            raise SweepError(f"machine file: no [{table}] table")
        body, n = re.subn(rf"(?m)^[ \t]*{re.escape(key)}[ \t]*=.*$", f"{key} = {float(v)!r}  # sweep variation {variation}",
                          section.group(1), count=1)
        if n != 1:
            raise SweepError(f"machine file: no line '{key} = ...' in [{table}]")
        text = text[:section.start(1)] + body + text[section.end(1):]
    return text


def runs_of(sweep):
    """Every combination, in a fixed order, with a stable id."""
    runs = []
    for scen in sweep["scenarios"]:
        sname = os.path.splitext(os.path.basename(scen))[0]
        for var in sweep["variations"]:
            for ctrl in sweep["controllers"]:
                for obs in sweep["observers"]:
                    for seed in sweep["seeds"]:
                        rid = f"{sname}-{var['name']}-{ctrl}-{obs}-s{seed}"
                        runs.append({"id": rid, "scenario": sname, "scenario_path": scen, "controller": ctrl,
                                     "observer": obs, "variation": var["name"], "seed": seed,
                                     "timing": var["timing"] is not None})
    return runs


def command(run, sweep, out, sim, keep_csv=False):
    """The run as one shell line: skips a done run, writes under .partial, renames when complete."""
    final = os.path.join(out, "runs", run["id"])
    part = final + ".partial"
    scenario = (os.path.join(out, "scenarios", run["variation"], os.path.basename(run["scenario_path"]))
                if run["timing"] else run["scenario_path"])
    args = [sim, "--scenario", scenario, "--controller", run["controller"], "--observer", run["observer"],
            "--seed", str(run["seed"]), "-m", os.path.join(out, "machines", run["variation"] + ".toml")]
    if sweep["duration_s"] is not None:
        args += ["--duration", repr(sweep["duration_s"])]
    q = shlex.quote
    # The summary only (a 10 s run's per-sample CSV is 10 MB: 12 GB for 1200 runs), unless --keep-csv.
    sim_line = (f"{' '.join(q(a) for a in args + ['-o', part])} > {q(part)}/log.txt 2>&1" if keep_csv else
                f"{' '.join(q(a) for a in args + ['--json', '--quiet'])} > {q(part)}/run.json 2> {q(part)}/log.txt")
    return (f"test -d {q(final)} || {{ rm -rf {q(part)} && mkdir -p {q(part)} && "
            f"{sim_line} && mv {q(part)} {q(final)}; }}")


def plan(args):
    machine_base = open(args.machine).read()
    sweep = load_sweep(args.sweep, args.machine)
    if not os.access(args.sim, os.X_OK):
        raise SweepError(f"--sim: {args.sim} is not an executable (build the project, or give its path)")
    out = os.path.abspath(args.output)
    os.makedirs(os.path.join(out, "machines"), exist_ok=True)
    os.makedirs(os.path.join(out, "runs"), exist_ok=True)
    for v in sweep["variations"]:
        with open(os.path.join(out, "machines", v["name"] + ".toml"), "w") as f:
            f.write(machine_text(machine_base, v["machine"], v["name"]))
        if v["timing"] is not None:  # the scenarios with the variation's [timing]
            os.makedirs(os.path.join(out, "scenarios", v["name"]), exist_ok=True)
            for scen in sweep["scenarios"]:
                with open(os.path.join(out, "scenarios", v["name"], os.path.basename(scen)), "w") as f:
                    f.write(scenario_text(open(scen).read(), v["timing"]))
    runs = runs_of(sweep)
    with open(os.path.join(out, "manifest.txt"), "w") as f:
        for r in runs:
            f.write(command(r, sweep, out, os.path.abspath(args.sim), getattr(args, "keep_csv", False)) + "\n")
    return sweep, runs, out


def done(out, run):
    return os.path.isdir(os.path.join(out, "runs", run["id"]))


class Progress:
    """A bar with the ETA on a terminal; a line every 10 % otherwise (CI logs)."""

    def __init__(self, total, done_before):
        self.total, self.before, self.t0 = total, done_before, time.monotonic()
        self.tty = sys.stderr.isatty()
        self.shown = -1

    def update(self, done_n):
        ran, el = done_n - self.before, time.monotonic() - self.t0
        eta = "?" if ran == 0 else f"{el / ran * (self.total - done_n):.0f} s"
        text = f"{done_n}/{self.total} runs, {el:.0f} s, ETA {eta}"
        if self.tty:
            sys.stderr.write(f"\r[{'#' * int(30 * done_n / self.total):<30}] {text}   ")
        elif (tenth := 10 * done_n // self.total) != self.shown:
            self.shown = tenth
            sys.stderr.write(f"excavator_sweep: {text}\n")
        sys.stderr.flush()

    def end(self):
        if self.tty:
            sys.stderr.write("\n")


def run(args):
    sweep, runs, out = plan(args)
    lines = open(os.path.join(out, "manifest.txt")).read().splitlines()
    todo = [(r, line) for r, line in zip(runs, lines) if not done(out, r)]
    already = len(runs) - len(todo)
    print(f"excavator_sweep: {len(runs)} runs, {already} done before, {len(todo)} to run on {args.jobs} processes",
          file=sys.stderr)
    failed = []
    n = already
    bar = Progress(len(runs), already)
    bar.update(n)
    with concurrent.futures.ThreadPoolExecutor(max_workers=args.jobs) as pool:
        futures = {pool.submit(subprocess.run, line, shell=True): r for r, line in todo}
        for fut in concurrent.futures.as_completed(futures):
            r = futures[fut]
            if fut.result().returncode != 0 or not done(out, r):
                failed.append(r["id"])
            n += 1
            bar.update(n)
    bar.end()
    for rid in failed:
        print(f"excavator_sweep: run {rid} failed; its output: {os.path.join(out, 'runs', rid + '.partial', 'log.txt')}",
              file=sys.stderr)
    collect_runs(sweep, runs, out)
    return 1 if failed else 0


def read_result(out, run):
    d = os.path.join(out, "runs", run["id"])
    js = [f for f in os.listdir(d) if f.endswith(".json")]
    if len(js) != 1:
        raise SweepError(f"{d}: expected one JSON summary, found {len(js)}")
    with open(os.path.join(d, js[0])) as f:
        j = json.load(f)
    row = {}
    for col, src in COLUMNS:
        if src == "run":
            row[col] = run[col]
        elif isinstance(src, tuple):
            row[col] = j[src[0]][src[1]]
        elif src != "derived":
            row[col] = j[src]
    row["keeps_every_bound"] = all(j[f"bound_violations_{e}"] == 0 for e in ERRORS)
    return row


def collect(args):
    sweep = load_sweep(args.sweep, args.machine)
    collect_runs(sweep, runs_of(sweep), os.path.abspath(args.output))
    return 0


def varied_keys(sweep):
    """The machine keys any variation of the sweep sets, and the timing values a random variation
    draws (timing.*): runs.csv's last columns."""
    return sorted({k for v in sweep["variations"] for k in v["columns"]})


def collect_runs(sweep, runs, out):
    rows = [read_result(out, r) for r in runs if done(out, r)]
    machine = {v["name"]: v["columns"] for v in sweep["variations"]}
    keys = varied_keys(sweep)
    with open(os.path.join(out, "runs.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow([c for c, _ in COLUMNS] + keys)
        for row in rows:  # a variation's values as its machine file has them (repr), blank where it sets none
            m = machine[row["variation"]]
            w.writerow([row[c] for c, _ in COLUMNS] + [repr(float(m[k])) if k in m else "" for k in keys])
    write_summary(sweep, runs, rows, out)
    write_figure(sweep, rows, out)
    print(f"excavator_sweep: {len(rows)} of {len(runs)} runs collected: {out}/runs.csv, summary.md, errors.png",
          file=sys.stderr)


def share(k, n):
    """'100 %' only when all: 199 of 200 is 99.5 %, never rounded up to all."""
    p = 100.0 * k / n
    return f"{p:.0f} %" if p == round(p) else f"{math.floor(p * 10) / 10:.1f} %"


def summary_table(rows):
    """The markdown table of summary.md (also docs/robustness.md's): per scenario, controller and observer."""
    lines = ["| scenario | controller | observer | runs | keep every bound | worst max \\|eps_n\\| mm "
             "| worst max \\|eps_t\\| mm | worst max \\|eps_phi\\| mrad | worst max \\|eps\\|/b n / t / phi "
             "| median boom spool travel /s |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    groups = {}
    for r in rows:
        groups.setdefault((r["scenario"], r["controller"], r["observer"]), []).append(r)
    for (scen, ctrl, obs), g in groups.items():
        keep = sum(r["keeps_every_bound"] for r in g)
        tv = sorted(r["boom_spool_total_variation_per_s"] for r in g)
        med = tv[len(tv) // 2] if len(tv) % 2 else 0.5 * (tv[len(tv) // 2 - 1] + tv[len(tv) // 2])
        lines.append(f"| {scen} | {ctrl} | {obs} | {len(g)} | {keep}/{len(g)} ({share(keep, len(g))}) "
                     f"| {1e3 * max(r['max_abs_eps_n_m'] for r in g):.3f} | {1e3 * max(r['max_abs_eps_t_m'] for r in g):.3f} "
                     f"| {1e3 * max(r['max_abs_eps_phi_rad'] for r in g):.2f} "
                     f"| {' / '.join('%.3f' % max(r['max_error_ratio_' + e] for r in g) for e in ERRORS)} | {med:.0f} |")
    return lines


def write_summary(sweep, runs, rows, out):
    lines = [f"# Sweep {sweep['name']}", "",
             f"{len(rows)} of {len(runs)} runs done. A run keeps every bound when no sample of the true tip's "
             "eps_n, eps_t or eps_phi reaches its prescribed bound.", ""]
    lines += summary_table(rows)
    keep = sum(r["keeps_every_bound"] for r in rows)
    lines += ["", f"All runs: {keep}/{len(rows)} keep every bound."]
    with open(os.path.join(out, "summary.md"), "w") as f:
        f.write("\n".join(lines) + "\n")


def read_runs_csv(path):
    """runs.csv back as rows: numbers as numbers, keeps_every_bound and end_stop_hit as bools."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    text = {"id", "scenario", "controller", "observer", "variation"}
    for r in rows:
        for k, v in r.items():
            if k in ("keeps_every_bound", "end_stop_hit"):
                r[k] = v == "True"
            elif k not in text and v != "":
                r[k] = int(v) if re.fullmatch(r"-?\d+", v) else float(v)
    return rows


def write_figure(sweep, rows, out):
    """Per scenario and error, the distribution of max |eps_i| / b_i(t) per controller: 1 is the bound."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    scen = sorted({r["scenario"] for r in rows})
    fig, axes = plt.subplots(len(scen) or 1, 3, figsize=(12, 3.2 * max(len(scen), 1)), squeeze=False)
    order = {c: n for n, c in enumerate(sweep["controllers"])} | {o: n for n, o in enumerate(sweep["observers"])}
    keys = sorted({(r["controller"], r["observer"]) for r in rows}, key=lambda k: (order[k[0]], order[k[1]]))
    for i, s in enumerate(scen):
        for k, e in enumerate(ERRORS):
            ax = axes[i][k]
            data = [[r[f"max_error_ratio_{e}"] for r in rows if r["scenario"] == s and
                     (r["controller"], r["observer"]) == key] for key in keys]
            ax.boxplot(data, labels=[c if o == "preset" else f"{c}\n{o}" for c, o in keys], whis=(0, 100))
            ax.axhline(1.0, color="black", linestyle="--", linewidth=1, label="the bound b(t)")
            ax.set_yscale("log")
            ax.set_title(f"{s}: max |eps_{e}| / b_{e}(t)", fontsize=9)
            ax.legend(loc="best", fontsize=7)
    fig.suptitle(f"Sweep {sweep['name']}: {len(rows)} runs; a run keeps a bound while its box stays under 1 "
                 "(box: quartiles, whiskers: the extremes)", fontsize=9)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "errors.png"), dpi=110)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("action", choices=("plan", "run", "collect"))
    ap.add_argument("sweep", help="the sweep file (TOML)")
    ap.add_argument("-o", "--output", required=True, help="the sweep's folder (created; reused on a restart)")
    ap.add_argument("-j", "--jobs", type=int, default=os.cpu_count() or 1, help="processes at once (default: every core)")
    ap.add_argument("-m", "--machine", default=os.path.join(REPO, "config", "machine.toml"),
                    help="machine file the variations start from (default: config/machine.toml)")
    ap.add_argument("--sim", default=os.path.join(REPO, "build", "default", "bin", "excavator_sim"),
                    help="the excavator_sim to run (default: build/default/bin/excavator_sim)")
    ap.add_argument("--keep-csv", action="store_true",
                    help="plan, run: keep each run's per-sample CSV too (about 1 MB per simulated second)")
    args = ap.parse_args()
    if args.jobs < 1:
        print("excavator_sweep: --jobs: expected at least 1", file=sys.stderr)
        return 2
    if not os.path.isfile(args.machine):
        print(f"excavator_sweep: --machine: no file {args.machine}", file=sys.stderr)
        return 2
    try:
        if args.action == "plan":
            _, runs, out = plan(args)
            print(f"excavator_sweep: {len(runs)} runs planned: {out}/manifest.txt", file=sys.stderr)
            return 0
        return run(args) if args.action == "run" else collect(args)
    except SweepError as e:
        print(f"excavator_sweep: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("\nexcavator_sweep: interrupted; `run` again resumes with the runs not done", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
