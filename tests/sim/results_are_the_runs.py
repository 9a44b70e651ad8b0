#!/usr/bin/env python3
"""The figures the docs give of the paper cases and the trench pass are the runs' own, made again
here with excavator_sim (the bench's lockstep runs give the same bits:
bench_lockstep_bus_equals_inprocess_case*):
  docs/results.md   must be, byte for byte, what tools/report/results_doc.py writes from the runs
                    (the main job rewrites it so; a difference is shown as a diff)
  README.md         its headline table, cell by cell: the run's number rounded to the cell's
                    decimals must be the cell; a row whose run is unknown, or a run missing, fails
                    (its last columns, the variation sets', are tests/sweep/robustness_claims.py's)

usage: results_are_the_runs.py BIN REPO
Exit status: 0 both hold, 1 a difference (each named), 2 bad use.
"""
import difflib
import json
import pathlib
import re
import subprocess
import sys
import tempfile

RUNS = [(c, k) for c in (1, 2) for k in ("proposed", "smoc", "esoc")]


def mm(key):
    return lambda s: s[key] * 1e3


def violations(s):
    return "%d / %d / %d" % (s["bound_violations_n"], s["bound_violations_t"], s["bound_violations_phi"])


# One entry per column of the README's headline table: how the run gives the cell.
HEADLINE_COLUMNS = [mm("max_abs_eps_n"), mm("max_abs_eps_t"), mm("max_abs_eps_phi"), violations]


def rows_of(text, first_header):
    """{run: (line number, [cells])} of the markdown table whose header starts with first_header."""
    rows, inside = {}, False
    for number, line in enumerate(text.splitlines(), 1):
        if line.startswith("| " + first_header + " |"):
            inside = True
            continue
        if inside and not line.startswith("|"):
            break
        if inside and not line.startswith("|---"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            rows[cells[0].strip("`")] = (number, cells[1:])
    return rows


def same(cell, value):
    if isinstance(value, str):
        return cell == value
    m = re.fullmatch(r"-?\d+(\.(\d+))?", cell)
    if not m:
        return False
    decimals = len(m.group(2) or "")
    return ("%.*f" % (decimals, value)) == cell


def check(name, text, header, columns, runs, problems):
    rows = rows_of(text, header)
    if not rows:
        problems.append(f"{name}: no table with the header '| {header} |'")
        return 0
    cells = 0
    for run, (number, row) in rows.items():
        if run not in runs:
            problems.append(f"{name}:{number}: row {run}: no such run")
            continue
        if len(row) < len(columns):  # columns after these: the sweeps' (tests/sweep/robustness_claims.py)
            problems.append(f"{name}:{number}: row {run} has {len(row)} cells, the runs give {len(columns)} columns")
            continue
        for i, (cell, column) in enumerate(zip(row, columns)):
            cells += 1
            value = column(runs[run])
            if not same(cell, value):
                problems.append(f"{name}:{number}: {run}, column {i + 2}: the doc says {cell}, the run gives {value}")
    problems.extend(f"{name}: no row for {run}" for run in runs if run not in rows)
    return cells


def sim(bin_dir, out, *args):
    return subprocess.run([str(bin_dir / "excavator_sim"), *args, "-o", str(out), "--json", "--quiet"],
                          capture_output=True, text=True, check=True, timeout=300).stdout


def results_doc_problems(bin_dir, repo, runs_dir, problems):
    trench_dir = runs_dir / "trench"
    for k in ("proposed", "smoc", "esoc"):
        for f in ("moving", "switched"):
            sim(bin_dir, trench_dir, "--scenario", str(repo / "scenarios/trench_pass.toml"), "--controller", k,
                "--task-frame", f)
    made = runs_dir / "results.md"
    subprocess.run(["/usr/bin/python3", str(repo / "tools/report/results_doc.py"), "--runs", str(runs_dir),
                    "--trench", str(trench_dir), "--output", str(made)], check=True, timeout=300)
    want, have = made.read_text().splitlines(), (repo / "docs/results.md").read_text().splitlines()
    diff = list(difflib.unified_diff(have, want, "docs/results.md (committed)", "from the runs", lineterm=""))
    if diff:
        problems.append("docs/results.md is not what results_doc.py makes of the runs (run bash tools/bench.sh, "
                        "or tools/report/results_doc.py on its runs):\n" + "\n".join(diff))


def main() -> int:
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    bin_dir, repo = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])
    problems, runs = [], {}
    with tempfile.TemporaryDirectory() as tmp:
        runs_dir = pathlib.Path(tmp)
        for c, k in RUNS:
            runs[f"case{c}_{k}"] = json.loads(sim(bin_dir, runs_dir, "--case", str(c), "--controller", k))
        results_doc_problems(bin_dir, repo, runs_dir, problems)
    n = check("README.md", (repo / "README.md").read_text(), "run", HEADLINE_COLUMNS, runs, problems)
    print(f"{len(runs)} paper runs and 6 trench runs; docs/results.md made from them and compared; "
          f"{n} cells of README.md compared")
    for p in problems:
        print("FAIL: " + p)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
