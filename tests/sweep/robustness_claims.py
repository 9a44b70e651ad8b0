#!/usr/bin/python3
"""The robustness numbers the docs give are the sweeps' own, and still what the code gives.

The main job (tools/bench.sh) runs the sweeps of docs/robustness.md and keeps each runs.csv as
docs/sweeps/<sweep>.csv. Here, in CI's time (22 runs of the 2584):
  1. each committed CSV has one row per run of its sweep file, in its order;
  2. a sample of 20 runs of the 200-run set (three plants, the softest among them, with every
     controller in both cases, and two more of Case 2's crossings), and those two plants' Case 2
     runs with the adaptive SMO, are run again through each sweep's own manifest: every cell of
     runs.csv equals the committed row's;
  3. the claims docs/robustness.md makes, over every committed run: the proposed law (Table 2's
     observer) keeps every bound in every Case 1 run; every Case 2 run of it that crosses a bound
     crosses only eps_n, by under 3.5 % of the bound, on a plant with a bulk modulus factor under 0.72;
     with the adaptive SMO it keeps every bound in every run of both cases;
  4. the README's headline columns per variation set, cell by cell, and docs/robustness.md's
     tables (each right after a `<!-- sweep table: NAME -->` line) are what the committed CSVs
     give (tools/report/robustness_doc.py, which the main job runs, writes those tables).

usage: robustness_claims.py BIN_DIR SOURCE_DIR
Exit status: 0 all hold, 1 a difference (each named), 2 bad use.
"""
import argparse
import csv
import difflib
import os
import subprocess
import sys
import tempfile

SETS = ("hydraulics_pm20", "hydraulics_pm20_observers", "payload_hydraulics_200", "payload_hydraulics_200_adaptive")
# Per set, the runs made again: three plants with every controller in both cases and two of Case
# 2's crossings; of the adaptive SMO's set, the same two plants of Case 2.
SAMPLES = {
    "payload_hydraulics_200": ([f"{s}-{p}-{c}-preset-s2" for p in ("plant001", "plant033", "plant066")
                                for s in ("case1_horizontal", "case2_slope45") for c in ("proposed", "smoc", "esoc")]
                               + ["case2_slope45-plant026-proposed-preset-s2", "case2_slope45-plant037-proposed-preset-s2"]),
    "payload_hydraulics_200_adaptive": ["case2_slope45-plant026-proposed-smo_adaptive-s2",
                                        "case2_slope45-plant037-proposed-smo_adaptive-s2"],
}
# The README's headline rows and the sweeps' scenario names.
CASE_SCENARIO = {"1": "case1_horizontal", "2": "case2_slope45"}
README_SETS = ("hydraulics_pm20", "payload_hydraulics_200")  # its columns 6 and 7, in this order
SOFT_OIL = 0.72      # bulk modulus factor under which Case 2's crossings lie (docs/robustness.md)
MAX_CROSSING = 1.035  # max |eps_n| / b_n of those crossings

failures = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what)
    if not ok:
        failures.append(what)


def raw_rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def keep_cell(rows, scenario, controller):
    g = [r for r in rows if r["scenario"] == scenario and r["controller"] == controller and r["observer"] == "preset"]
    return f"{sum(r['keeps_every_bound'] for r in g)}/{len(g)}" if g else None


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("bin")
    ap.add_argument("src")
    a = ap.parse_args()
    sys.path.insert(0, os.path.join(a.src, "tools", "sweep"))
    import excavator_sweep as sw

    committed, typed = {}, {}
    for name in SETS:
        path = os.path.join(a.src, "docs", "sweeps", name + ".csv")
        if not os.path.isfile(path):
            check(False, f"docs/sweeps/{name}.csv exists (bash tools/bench.sh writes it)")
            continue
        committed[name], typed[name] = raw_rows(path), sw.read_runs_csv(path)
        sweep = sw.load_sweep(os.path.join(a.src, "sweeps", name + ".toml"), os.path.join(a.src, "config", "machine.toml"))
        ids = [r["id"] for r in sw.runs_of(sweep)]
        check([r["id"] for r in committed[name]] == ids,
              f"docs/sweeps/{name}.csv: one row per run of sweeps/{name}.toml, in its order ({len(committed[name])} of {len(ids)})")

    # 2. The samples, run again through each sweep's own manifest lines.
    for sample_set, sample in SAMPLES.items():
        if sample_set not in committed:
            continue
        with tempfile.TemporaryDirectory(prefix="robustness_") as tmp:
            args = argparse.Namespace(sweep=os.path.join(a.src, "sweeps", sample_set + ".toml"),
                                      machine=os.path.join(a.src, "config", "machine.toml"),
                                      sim=os.path.join(a.bin, "excavator_sim"), output=tmp)
            sweep, runs, out = sw.plan(args)
            lines = dict(zip((r["id"] for r in runs), open(os.path.join(out, "manifest.txt")).read().splitlines()))
            missing = [i for i in sample if i not in lines]
            check(not missing, f"{sample_set}: the sample's runs are runs of the sweep (missing: {missing})")
            procs = []
            for rid in sample:
                if rid in lines:
                    procs.append(subprocess.Popen(lines[rid], shell=True))
                    if len(procs) >= 2:
                        procs.pop(0).wait()
            for p in procs:
                p.wait()
            sw.collect_runs(sweep, runs, out)
            again = {r["id"]: r for r in raw_rows(os.path.join(out, "runs.csv"))}
            want = {r["id"]: r for r in committed[sample_set]}
            check(sorted(again) == sorted(sample), f"{sample_set}: the {len(sample)} sample runs ran ({len(again)} collected)")
            for rid in sample:
                if rid in again:
                    diff = [k for k in want[rid] if want[rid][k] != again[rid].get(k)]
                    check(not diff, f"{rid}: runs again to the committed row" +
                          (f" (differs in {', '.join(diff[:4])}: committed {want[rid][diff[0]]}, now {again[rid][diff[0]]})"
                           if diff else ""))

    # 3. The claims over every committed run.
    for name, rows in typed.items():
        adaptive = [r for r in rows if r["controller"] == "proposed" and r["observer"] == "smo_adaptive"]
        if adaptive:
            check(all(r["keeps_every_bound"] for r in adaptive),
                  f"{name}: the proposed law on the adaptive SMO keeps every bound in all {len(adaptive)} runs "
                  f"({sum(r['keeps_every_bound'] for r in adaptive)} do)")
        prop = [r for r in rows if r["controller"] == "proposed" and r["observer"] == "preset"]
        if not prop:
            continue
        c1 = [r for r in prop if r["scenario"] == "case1_horizontal"]
        check(bool(c1) and all(r["keeps_every_bound"] for r in c1),
              f"{name}: the proposed law keeps every bound in all {len(c1)} Case 1 runs "
              f"({sum(r['keeps_every_bound'] for r in c1)} do)")
        crossed = [r for r in prop if r["scenario"] == "case2_slope45" and not r["keeps_every_bound"]]
        odd = [r["id"] for r in crossed
               if r["bound_violations_t"] or r["bound_violations_phi"] or r["max_error_ratio_n"] >= MAX_CROSSING
               or not r.get("plant_truth.bulk_modulus_factor", 1.0) < SOFT_OIL]
        worst = max((r["max_error_ratio_n"] for r in crossed), default=0.0)
        check(not odd, f"{name}: Case 2's {len(crossed)} crossing runs of the proposed law cross eps_n only, by under "
                       f"{100 * (MAX_CROSSING - 1):.1f} % (worst {worst:.4f} of b_n), with bulk modulus factor "
                       f"under {SOFT_OIL} (not so: {odd})")

    # 4. The README's columns and docs/robustness.md's tables.
    readme = open(os.path.join(a.src, "README.md")).read().splitlines()
    header = next((n for n, l in enumerate(readme) if l.startswith("| run |")), None)
    check(header is not None, "README.md has the headline table ('| run |')")
    cells = 0
    if header is not None:
        n = header + 2
        while n < len(readme) and readme[n].startswith("|"):
            row = [c.strip() for c in readme[n].strip().strip("|").split("|")]
            case, ctrl = row[0][len("case"):].split("_", 1)
            for col, name in enumerate(README_SETS, start=5):
                want = keep_cell(typed.get(name, []), CASE_SCENARIO[case], ctrl)
                cells += 1
                check(len(row) > col and row[col] == want,
                      f"README.md:{n + 1}: {row[0]}, {name}: the doc says {row[col] if len(row) > col else None}, "
                      f"docs/sweeps/{name}.csv gives {want}")
            n += 1
    sys.path.insert(0, os.path.join(a.src, "tools", "report"))
    import robustness_doc
    robustness = open(os.path.join(a.src, "docs", "robustness.md")).read()
    for name in typed:
        check(f"<!-- sweep table: {name} -->" in robustness.splitlines(), f"docs/robustness.md has the table of {name}")
    made = robustness_doc.rewrite(robustness, os.path.join(a.src, "docs", "sweeps"))
    diff = list(difflib.unified_diff(robustness.splitlines(), made.splitlines(), "docs/robustness.md (committed)",
                                     "from docs/sweeps/*.csv", lineterm=""))
    check(not diff, "docs/robustness.md's sweep tables are what tools/report/robustness_doc.py makes of "
                    "docs/sweeps/*.csv" + ("\n" + "\n".join(diff) if diff else ""))
    print(f"{len(failures)} failure(s); {cells} README cells compared")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
