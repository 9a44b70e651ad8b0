#!/usr/bin/python3
"""tools/benchmarks/report.py's history: a run's figures appended as one row under the fixed
header (a new file gets the header), every row kept, the plot written beside the CSV, and a CSV
whose header is not the history's refused (exit 2, naming the file) and left as it was."""
import os
import subprocess
import sys
import tempfile

sys.dont_write_bytecode = True
here = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(here, "..", "..", "tools", "benchmarks"))
import report  # noqa: E402


def figures(n):
    f = {k: None for k in report.HISTORY_COLUMNS}
    f.update(commit=f"c{n}", date=f"2026-12-2{n} 00:00 UTC", machine="test x2", quick=0, period_median_us=1.0 + n,
             e2e_udp_p99_us=90.0, lockstep_rtf=10.0 + n, inprocess_rtf=40.0)
    return f


def main():
    failures = []
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "sub", "history.csv")
        report.append_history(path, figures(1))
        rows = report.append_history(path, figures(2))
        text = open(path).read().splitlines()
        if text[0] != ",".join(report.HISTORY_COLUMNS):
            failures.append(f"header {text[0]!r}")
        if len(text) != 3 or [r["commit"] for r in rows] != ["c1", "c2"]:
            failures.append(f"rows {text[1:]}")
        if rows[1]["period_median_us"] != "3.0" or rows[1]["udp_rtt_p50_us"] != "":
            failures.append(f"cells {rows[1]}")
        if not os.path.getsize(os.path.join(d, "sub", "history.png")) > 1000:
            failures.append("no plot")
        bad = os.path.join(d, "bad.csv")
        with open(bad, "w") as f:
            f.write("commit,date\nx,y\n")
        raw = os.path.join(d, "raw")
        os.mkdir(raw)
        r = subprocess.run([sys.executable, os.path.join(here, "..", "..", "tools", "benchmarks", "report.py"), "--raw", raw,
                            "--output", os.path.join(d, "B.md"), "--history", bad], capture_output=True, text=True)
        if r.returncode != 2 or "error:" not in r.stderr:
            failures.append(f"missing raw files: exit {r.returncode}, {r.stderr!r}")
        try:
            report.append_history(bad, figures(3))
            failures.append("a CSV with another header was accepted")
        except report.HistoryError as e:
            if bad not in str(e):
                failures.append(f"the refusal does not name the file: {e}")
        if open(bad).read() != "commit,date\nx,y\n":
            failures.append("the refused CSV was changed")
    for f in failures:
        print("FAIL:", f)
    print("history: append, header, plot and refusal checked" if not failures else "")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
