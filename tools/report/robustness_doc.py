#!/usr/bin/python3
"""Rewrite docs/robustness.md's sweep tables from the sweeps' committed runs.

Each table that follows a line `<!-- sweep table: NAME -->` is replaced by the sweep tool's own
summary table of docs/sweeps/NAME.csv (the runs.csv the main job keeps); nothing else in the file
changes. tools/bench.sh runs it after the sweeps; tests/sweep/robustness_claims.py checks that
the file is what it writes.

usage: robustness_doc.py [--doc docs/robustness.md] [--data docs/sweeps]
Exit status: 0 written (or already so), 2 a marker's CSV missing or unreadable.
"""
import argparse
import os
import re
import sys

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(REPO, "tools", "sweep"))
import excavator_sweep  # noqa: E402

MARKER = re.compile(r"^<!-- sweep table: ([A-Za-z0-9_-]+) -->$")


def rewrite(text, data_dir):
    """The text with every marked table made from its CSV; raises OSError/ValueError on bad data."""
    lines, out, i = text.splitlines(), [], 0
    while i < len(lines):
        out.append(lines[i])
        m = MARKER.match(lines[i])
        i += 1
        if not m:
            continue
        rows = excavator_sweep.read_runs_csv(os.path.join(data_dir, m.group(1) + ".csv"))
        if not rows:
            raise ValueError(f"{data_dir}/{m.group(1)}.csv has no runs")
        while i < len(lines) and lines[i].startswith("|"):  # the old table
            i += 1
        out += excavator_sweep.summary_table(rows)
    return "\n".join(out) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--doc", default=os.path.join(REPO, "docs", "robustness.md"))
    ap.add_argument("--data", default=os.path.join(REPO, "docs", "sweeps"))
    a = ap.parse_args()
    try:
        text = open(a.doc).read()
        new = rewrite(text, a.data)
    except (OSError, ValueError, KeyError) as e:
        print(f"robustness_doc: {e}", file=sys.stderr)
        return 2
    if new != text:
        with open(a.doc, "w") as f:
            f.write(new)
    print(f"robustness_doc: {a.doc} {'rewritten' if new != text else 'unchanged'}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
