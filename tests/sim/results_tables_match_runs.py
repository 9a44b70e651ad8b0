#!/usr/bin/env python3
"""The paper-case numbers the docs quote are the runs' own: README.md's headline table and
docs/results.md's table of the six runs, cell by cell, against fresh runs of excavator_sim
(the bench's runs give the same bits: bench_lockstep_bus_equals_inprocess_case*).

Each cell is compared as printed: the run's number rounded to the cell's decimals must be the
cell. A table row whose run is unknown, or a run missing from a table, fails too.

usage: results_tables_match_runs.py BIN REPO
Exit status: 0 every cell matches, 1 a cell or a row does not (each named), 2 bad use.
"""
import json
import pathlib
import re
import subprocess
import sys

RUNS = [(c, k) for c in (1, 2) for k in ("proposed", "smoc", "esoc")]


def mm(key):
    return lambda s: s[key] * 1e3


def violations(s):
    return "%d / %d / %d" % (s["bound_violations_n"], s["bound_violations_t"], s["bound_violations_phi"])


def rise_ms(s):
    return "/".join("%d" % round(t * 1e3) for t in s["d_hat_rise_time_90"])


# One entry per column, in the tables' order: how the run gives the cell.
RESULTS_COLUMNS = [
    mm("max_abs_eps_n"), mm("rms_eps_n"), mm("steady_max_abs_eps_n"), mm("max_abs_eps_t"),
    mm("max_abs_eps_phi"),  # mrad
    violations, rise_ms, lambda s: s["rms_velocity_estimate_error"],
    lambda s: s["max_abs_cylinder_force"] / 1e3, lambda s: s["saturated_cycles"],
]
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
        if len(row) != len(columns):
            problems.append(f"{name}:{number}: row {run} has {len(row)} cells, the table {len(columns)} columns")
            continue
        for i, (cell, column) in enumerate(zip(row, columns)):
            cells += 1
            value = column(runs[run])
            if not same(cell, value):
                problems.append(f"{name}:{number}: {run}, column {i + 2}: the doc says {cell}, the run gives {value}")
    problems.extend(f"{name}: no row for {run}" for run in runs if run not in rows)
    return cells


def main() -> int:
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    bin_dir, repo = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])
    runs = {}
    for c, k in RUNS:
        out = subprocess.run([str(bin_dir / "excavator_sim"), "--case", str(c), "--controller", k, "--json", "--quiet"],
                             capture_output=True, text=True, check=True, timeout=300).stdout
        runs[f"case{c}_{k}"] = json.loads(out)
    problems = []
    n = check("docs/results.md", (repo / "docs/results.md").read_text(), "run", RESULTS_COLUMNS, runs, problems)
    n += check("README.md", (repo / "README.md").read_text(), "run", HEADLINE_COLUMNS, runs, problems)
    print(f"{len(runs)} runs; {n} cells of docs/results.md and README.md compared")
    for p in problems:
        print("FAIL: " + p)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
