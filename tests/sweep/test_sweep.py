#!/usr/bin/python3
"""The sweep tool on tests/sweep/small.toml (24 runs of 2 s): a full run, a restart, the same
manifest under GNU parallel (locally and through --sshlogin's local login ':'), and refusals.

usage: test_sweep.py BIN_DIR SOURCE_DIR
"""
import csv
import json
import os
import shutil
import subprocess
import sys
import tempfile

BIN, SRC = sys.argv[1], sys.argv[2]
SWEEP = os.path.join(SRC, "tools", "sweep", "excavator_sweep.py")
SMALL = os.path.join(SRC, "tests", "sweep", "small.toml")
SIM = os.path.join(BIN, "excavator_sim")
failures = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what)
    if not ok:
        failures.append(what)


def sweep(action, sweep_file, out, *extra):
    r = subprocess.run(["/usr/bin/python3", SWEEP, action, sweep_file, "-o", out, "--sim", SIM, *extra],
                       capture_output=True, text=True)
    return r.returncode, r.stderr


def rows(out):
    with open(os.path.join(out, "runs.csv"), newline="") as f:
        return list(csv.DictReader(f))


def summaries(out):
    """Each run's JSON without its wall-clock time (the only key that differs between runs)."""
    res = {}
    for d in sorted(os.listdir(os.path.join(out, "runs"))):
        for f in os.listdir(os.path.join(out, "runs", d)):
            if f.endswith(".json"):
                j = json.load(open(os.path.join(out, "runs", d, f)))
                j.pop("wall_s")
                res[d] = j
    return res


tmp = tempfile.mkdtemp(prefix="sweep_test_")
try:
    a = os.path.join(tmp, "a")
    rc, err = sweep("run", SMALL, a, "-j", "2", "--keep-csv")
    check(rc == 0, f"run: exit 0 ({rc}) {err[-300:] if rc else ''}")
    r = rows(a)
    check(len(r) == 24, f"runs.csv has one row per run: {len(r)} of 2 scenarios x 3 variations x 2 controllers x 2 seeds")
    check(len({x["id"] for x in r}) == 24, "every run has its own id")
    check(open(os.path.join(a, "errors.png"), "rb").read(8) == b"\x89PNG\r\n\x1a\n", "errors.png is a PNG")
    summary = open(os.path.join(a, "summary.md")).read()
    keep = sum(x["keeps_every_bound"] == "True" for x in r)
    check(f"All runs: {keep}/24 keep every bound." in summary, f"summary.md states the share ({keep}/24)")
    check("excavator_sweep: 24/24 runs" in err, "progress reaches 24/24")
    # max_error_ratio is the largest |eps_i| / b_i(t) of the run's own per-sample CSV.
    worst = 0.0
    for x in r:
        d = os.path.join(a, "runs", x["id"])
        with open(os.path.join(d, next(f for f in os.listdir(d) if f.endswith(".csv"))), newline="") as f:
            samples = list(csv.DictReader(f))
        for e, unit in (("n", "m"), ("t", "m"), ("phi", "rad")):
            direct = max(abs(float(y[f"eps_{e}_{unit}"])) / float(y[f"b_{e}_{unit}"]) for y in samples)
            worst = max(worst, abs(direct - float(x[f"max_error_ratio_{e}"])))
    check(worst < 1e-12, f"max_error_ratio_* equal max |eps|/b of each run's CSV (largest difference {worst:.1e})")
    check(all((float(x["max_error_ratio_n"]) < 1) == (x["bound_violations_n"] == "0") for x in r),
          "max_error_ratio_n under 1 exactly when no eps_n sample reaches its bound")
    # The variation reaches the plant: the same run with a softer oil differs.
    by = {x["id"]: x for x in r}
    nom, soft = by["case1_horizontal-nominal-proposed-preset-s1"], by["case1_horizontal-bulk_modulus_low-proposed-preset-s1"]
    check(nom["max_abs_eps_n_m"] != soft["max_abs_eps_n_m"], "bulk modulus 0.64 changes the run")
    check(soft["plant_truth.bulk_modulus_factor"] == "0.64" and nom["plant_truth.bulk_modulus_factor"] == "",
          "runs.csv has the variation's value, blank where it sets none")
    machine = open(os.path.join(a, "machines", "bulk_modulus_low.toml")).read()
    check("bulk_modulus_factor = 0.64  # sweep variation bulk_modulus_low" in machine, "the variation's machine file")
    # The timing variation reaches the plant node: its runs miss commands, the others none.
    missed = {k: v["valve_driver"]["missed_commands"] for k, v in summaries(a).items()}
    timed = [n for k, n in missed.items() if "-bench_timing-" in k]
    check(len(timed) == 8 and all(n > 0 for n in timed) and all(n == 0 for k, n in missed.items() if "-bench_timing-" not in k),
          f"missed commands only where [timing] says so: {sorted(timed)}")

    # Restart: three runs lost and one interrupted mid-write are redone, the others are not.
    before = summaries(a)
    lost = sorted(before)[:3]
    for d in lost:
        shutil.rmtree(os.path.join(a, "runs", d))
    os.makedirs(os.path.join(a, "runs", lost[0] + ".partial"))  # an interrupted run leaves this
    rc, err = sweep("run", SMALL, a, "-j", "2", "--keep-csv")
    check(rc == 0 and "24 runs, 21 done before, 3 to run" in err, f"restart runs only the 3 missing: {err.splitlines()[0]}")
    check(summaries(a) == before, "the redone runs equal the first ones (all but wall_s)")
    check(not os.path.exists(os.path.join(a, "runs", lost[0] + ".partial")), "the interrupted run's .partial is gone")

    # The manifest under GNU parallel, then through --sshlogin with ':' (the local machine).
    for name, opts in (("b", ["-j", "2"]), ("c", ["--sshlogin", "2/:"])):
        out = os.path.join(tmp, name)
        rc, err = sweep("plan", SMALL, out)
        check(rc == 0, f"plan {name}")
        with open(os.path.join(out, "manifest.txt")) as m:
            p = subprocess.run(["parallel", *opts], stdin=m, capture_output=True, text=True)
        check(p.returncode == 0, f"parallel {' '.join(opts)} < manifest.txt: exit {p.returncode} {p.stderr[-300:]}")
        rc, err = sweep("collect", SMALL, out)
        check(rc == 0 and rows(out) == rows(a), f"parallel {' '.join(opts)}: runs.csv equals the tool's own run")
        check(not any(f.endswith(".csv") for d in os.listdir(os.path.join(out, "runs"))
                      for f in os.listdir(os.path.join(out, "runs", d))),
              f"parallel {' '.join(opts)}: without --keep-csv the runs keep no per-sample CSV")

    # Bad sweep files: refused with exit 2, naming what is wrong; nothing is run.
    bad_cases = {
        'controllers = ["proposed", "pid"]': "sweep.controllers",
        'seeds = [1, 1]': "sweep.seeds",
        'colour = "red"': "unknown key(s) colour",
        'scenarios = ["scenarios/none.toml"]': "no file 'scenarios/none.toml'",
        'duration_s = nan': "sweep.duration_s",
        'scenarios = ["scenarios/case1_horizontal.toml", "tests/sweep/../../scenarios/case1_horizontal.toml"]':
            "a name of its own",
    }
    base = open(SMALL).read()
    for line, expected in bad_cases.items():
        key = line.split(" =")[0]
        text = "\n".join(l for l in base.splitlines() if not l.startswith(key + " ="))
        text = text.replace("[sweep]\n", f"[sweep]\n{line}\n")
        f = os.path.join(tmp, "bad.toml")
        open(f, "w").write(text)
        out = os.path.join(tmp, "bad")
        rc, err = sweep("run", f, out)
        check(rc == 2 and expected in err and not os.path.exists(os.path.join(out, "runs")),
              f"refused ({expected!r}): exit {rc}, {err.strip()}")
    f = os.path.join(tmp, "bad.toml")
    for old, new, expected in (('actuation_delay = "bench"', 'actuation_delay = "gauss"', "timing.actuation_delay"),
                               ('missed_command_probability = 0.01', 'missed_command_probability = 0.7', "outside [0, 0.5]"),
                               ('missed_command_probability = 0.01', 'jitter = 1', "unknown key(s) jitter"),
                               ('missed_command_probability = 0.01', 'valve_update_every_periods = 2.5',
                                "timing.valve_update_every_periods: expected a whole number from 1 to 50, got 2.5"),
                               ('missed_command_probability = 0.01', 'valve_update_every_periods = 0',
                                "timing.valve_update_every_periods")):
        open(f, "w").write(base.replace(old, new))
        rc, err = sweep("plan", f, os.path.join(tmp, "bad3"))
        check(rc == 2 and expected in err, f"a bad timing is refused ({expected!r}): {err.strip()}")
    open(f, "w").write(base.replace('"plant_truth.bulk_modulus_factor"', '"valve.kv"'))
    rc, err = sweep("plan", f, os.path.join(tmp, "bad2"))
    check(rc == 2 and "'valve.kv' is not a key a variation may set" in err,
          f"a variation may set only the plant's truth: {err.strip()}")
    # A sensor-noise variation and the payload reach their tables of the machine file.
    open(f, "w").write(base.replace('{ "plant_truth.bulk_modulus_factor" = 0.64 }',
                                    '{ "sensors.encoder_noise_counts" = 2.0, "plant_truth.payload_mass_kg" = 4.5 }'))
    rc, err = sweep("plan", f, os.path.join(tmp, "noise"))
    text = open(os.path.join(tmp, "noise", "machines", "bulk_modulus_low.toml")).read()
    sensors = text[text.index("[sensors]"):text.index("[limits]")]
    truth = text[text.index("[plant_truth]"):]
    check(rc == 0 and "encoder_noise_counts = 2.0  # sweep variation" in sensors
          and "payload_mass_kg = 4.5  # sweep variation" in truth, "sensors and payload keys set in their tables")

    # A random variation's timing drawn per plant: each plant its own fixed delay (on the 0.1 ms
    # steps) and missed share, within the ranges; runs.csv has the drawn values; the runs act on them.
    late = os.path.join(tmp, "late.toml")
    head = ('[sweep]\nname = "late"\nscenarios = ["scenarios/case1_horizontal.toml"]\ncontrollers = ["proposed"]\n'
            'seeds = [1]\nduration_s = 2.0\n\n[[random_variation]]\nname = "late"\ncount = 3\nseed = 7\n')
    open(late, "w").write(head + "timing = { actuation_delay_ms = [0.2, 1.0], missed_command_probability = [0.01, 0.05] }\n")
    out = os.path.join(tmp, "late")
    rc, err = sweep("run", late, out, "-j", "2")
    check(rc == 0, f"a sweep drawing timing per plant runs ({rc}) {err[-300:] if rc else ''}")
    r = rows(out) if rc == 0 else []
    delays = [float(x["timing.actuation_delay_ms"]) for x in r]
    shares = [float(x["timing.missed_command_probability"]) for x in r]
    check(len(r) == 3 and len(set(delays)) > 1 and len(set(shares)) == 3, f"three plants, their own draws: {delays}, {shares}")
    check(all(0.2 <= d <= 1.0 and abs(d * 10 - round(d * 10)) < 1e-9 for d in delays) and all(0.01 <= p <= 0.05 for p in shares),
          "each delay within [0.2, 1.0] ms on a 0.1 ms step, each share within [0.01, 0.05]")
    for x, d, p in zip(r, delays, shares):
        v = summaries(out)[x["id"]]["valve_driver"]
        n = v["valve_commands"] + v["missed_commands"] if "valve_commands" in v else 2000
        sigma = (n * p * (1 - p)) ** 0.5
        check(abs(v["missed_commands"] - n * p) < 4 * sigma + 1,
              f"{x['id']}: {v['missed_commands']} commands missed of about {n} at p = {p:.4f} (4 sigma {4 * sigma:.1f})")
        check(abs(v["sync_to_actuation_mean_s"] - d * 1e-3) < 1e-9 and abs(v["sync_to_actuation_max_s"] - d * 1e-3) < 1e-9,
              f"{x['id']}: every command acts {v['sync_to_actuation_mean_s'] * 1e3:.3f} ms (mean; max "
              f"{v['sync_to_actuation_max_s'] * 1e3:.3f}) after its SYNC for a drawn delay of {d:.1f} ms")
    # A valve bus slower than the loop: the valves take every 5th command, the driver every one.
    slow = os.path.join(tmp, "slow.toml")
    open(slow, "w").write(head.split("[[random_variation]]")[0].replace('name = "late"', 'name = "slow"') +
                          '[[variation]]\nname = "j1939_rate"\ntiming = { valve_update_every_periods = 5 }\n')
    out = os.path.join(tmp, "slow")
    rc, err = sweep("run", slow, out)
    check(rc == 0, f"a sweep with the valves updated every 5th period runs ({rc}) {err[-300:] if rc else ''}")
    if rc == 0:
        scen = open(os.path.join(out, "scenarios", "j1939_rate", "case1_horizontal.toml")).read()
        v = next(iter(summaries(out).values()))["valve_driver"]
        n, held = v["valve_commands"], v["held_commands"]
        check("valve_update_every_periods = 5\n" in scen and n > 1000 and abs(held - 0.8 * n) < 1,
              f"the scenario says 5 (a whole number) and the valves hold 4 of 5 commands: {held} of {n}")
    for timing, expected in (("{ actuation_delay_ms = [1.5, 3.0] }", "timing.actuation_delay_ms: expected [low, high] within [0.1, 2.1]"),
                             ('{ actuation_delay = "bench", actuation_delay_ms = [0.1, 0.2] }', "excludes actuation_delay"),
                             ("{ missed_command_probability = [0.2, 0.1] }", "timing.missed_command_probability: expected [low, high]")):
        open(late, "w").write(head + f"timing = {timing}\n")
        rc, err = sweep("plan", late, os.path.join(tmp, "late_bad"))
        check(rc == 2 and expected in err, f"a bad timing range is refused ({expected!r}): {err.strip()}")
finally:
    shutil.rmtree(tmp, ignore_errors=True)

print(f"{len(failures)} failure(s)")
sys.exit(1 if failures else 0)
