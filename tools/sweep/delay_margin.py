#!/usr/bin/python3
"""The delay margin against the force-loop gain: both paper cases, the proposed law, the valves
acting a fixed delay after each sample (excavator_sim --actuation-offset-us, as CANopen's
synchronous RPDOs), for each force-loop gain; one markdown table of max |eps_n| and the samples
that reach a bound, and each gain's margin (the largest delay of the grid with every bound kept
in both cases). With --valve-update-periods, a row per gain and update rate: the valves take a
new command only every N periods and hold it (scenario [timing] valve_update_every_periods, as a
J1939 driver on a 500 kbit/s bus). --observer runs the law on one of excavator_sim's observers
(default: Table 2's SMO). In process and deterministic: the same table on every machine.

usage: delay_margin.py [--sim PATH] [--gains 300,200,150,100] [--delays-ms 0,0.3,...]
                       [--valve-update-periods 1,5] [--observer smo_adaptive] [-j N] [-o FILE]
       delay_margin.py --doc FILE [--check]   each table after one of FILE's lines
                                             `<!-- delay margin table: OPTIONS -->`, made again with
                                             its OPTIONS and written there (--check: only compared)
Exit status: 0 written (--check: the same), 1 a run failed or (--check) the table differs, 2 bad use.
"""
import argparse
import concurrent.futures
import json
import os
import re
import subprocess
import sys
import tempfile

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CASES = {1: "scenarios/case1_horizontal.toml", 2: "scenarios/case2_slope45.toml"}
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from excavator_sweep import OBSERVERS  # noqa: E402  (the sweep tool's list of excavator_sim's observers)


def bad(message):
    print(f"delay_margin: {message}", file=sys.stderr)
    sys.exit(2)


def numbers(text, what, lo, hi):
    try:
        v = [float(x) for x in text.split(",")]
    except ValueError:
        bad(f"{what}: expected numbers separated by commas, got {text!r}")
    outside = [x for x in v if not lo <= x <= hi]
    if outside or not v:
        bad(f"{what}: {outside or text!r} outside [{lo}, {hi}]")
    return v


def with_gain(text, gain, update_periods):
    out, n = re.subn(r"(?m)^force_loop_gain_1_s\s*=.*$", f"force_loop_gain_1_s = {gain!r}", text)
    if n != 1:
        bad("the scenario has no line 'force_loop_gain_1_s = ...'")
    if update_periods != 1:
        if re.search(r"(?m)^\[timing\]", out):
            bad("the scenario has a [timing] table of its own")
        out += f"\n[timing]\nvalve_update_every_periods = {update_periods}\n"
    return out


def run(sim, scenario, delay_ms, observer, tmp):
    out = tempfile.mkdtemp(dir=tmp)
    chosen = [] if observer == "preset" else ["--observer", observer]
    p = subprocess.run([sim, "--scenario", scenario, "--controller", "proposed", *chosen, "--actuation-offset-us",
                        repr(delay_ms * 1e3), "--json", "--quiet", "-o", out], capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError(f"{scenario} at {delay_ms} ms: exit {p.returncode}\n{p.stderr[-800:]}")
    return json.loads(p.stdout)


MARKER = re.compile(r"^<!-- delay margin table: (.*) -->$")


def doc_table(path, check, a):
    """--doc: each marked table of `path` made again with its marker's options; 0 same or written."""
    lines = open(path).read().splitlines()
    marks = [i for i, l in enumerate(lines) if MARKER.match(l)]
    if not marks:
        bad(f"--doc: {path} has no line '<!-- delay margin table: OPTIONS -->'")
    status, changed = 0, False
    for at in reversed(marks):  # from the end: a rewritten table moves no marker above it
        opts = a.__dict__ | vars(parser().parse_args(MARKER.match(lines[at]).group(1).split()))
        opts.update(sim=a.sim, jobs=a.jobs)
        made = table(argparse.Namespace(**opts))
        if made is None:
            return 1
        end = at + 1
        while end < len(lines) and lines[end].startswith("|"):
            end += 1
        if lines[at + 1:end] == made.splitlines():
            print(f"delay_margin: {path}:{at + 2}: the table is what the runs give", file=sys.stderr)
        elif check:
            print(f"delay_margin: {path}:{at + 2}: the table differs from the runs'; they give:\n{made}", file=sys.stderr)
            status = 1
        else:
            lines[at + 1:end] = made.splitlines()
            changed = True
            print(f"delay_margin: {path}:{at + 2}: table rewritten", file=sys.stderr)
    if changed:
        with open(path, "w") as f:
            f.write("\n".join(lines) + "\n")
    return status


def parser():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sim", default=os.path.join(REPO, "build", "default", "bin", "excavator_sim"))
    ap.add_argument("--gains", default="300,200,150,100", help="force-loop gains, 1/s (default %(default)s)")
    ap.add_argument("--delays-ms", default="0,0.3,0.6,0.9,1.2,1.5,1.8", help="delays, ms (default %(default)s)")
    ap.add_argument("--valve-update-periods",
                    help="the valves take a new command every N periods, N from 1 to 50: a row for each N given")
    ap.add_argument("--observer", default="preset", choices=OBSERVERS,
                    help="the proposed law's observer (excavator_sim --observer; default %(default)s: Table 2's SMO)")
    ap.add_argument("-j", "--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("-o", "--output", help="write the table here too")
    ap.add_argument("--doc", help="the markdown file whose marked table to make again (see above)")
    ap.add_argument("--check", action="store_true", help="with --doc: compare only")
    return ap


def main():
    a = parser().parse_args()
    if a.check and not a.doc:
        bad("--check goes with --doc")
    if a.doc:
        return doc_table(a.doc, a.check, a)
    text = table(a)
    if text is None:
        return 1
    print(text, end="")
    if a.output:
        with open(a.output, "w") as f:
            f.write(text)
    return 0


def table(a):
    """The markdown table for a's grid, or None when a run failed (said on stderr)."""
    gains = numbers(a.gains, "--gains", 1.0, 10000.0)
    delays = numbers(a.delays_ms, "--delays-ms", 0.0, 5.0)
    updates = [1] if a.valve_update_periods is None else numbers(a.valve_update_periods, "--valve-update-periods", 1, 50)
    if any(u != int(u) for u in updates):
        bad(f"--valve-update-periods: whole numbers of periods, got {a.valve_update_periods!r}")
    updates = [int(u) for u in updates]
    if not os.access(a.sim, os.X_OK):
        bad(f"--sim: {a.sim} is not an executable (build the project, or give its path)")
    if a.jobs < 1:
        bad("-j: at least 1")
    res = {}
    with tempfile.TemporaryDirectory(prefix="delay_margin_") as tmp:
        jobs = {}
        with concurrent.futures.ThreadPoolExecutor(max_workers=a.jobs) as pool:
            for g in gains:
                for u in updates:
                    for c, path in CASES.items():
                        scen = os.path.join(tmp, f"case{c}_k{g:g}_u{u}.toml")
                        with open(os.path.join(REPO, path)) as f, open(scen, "w") as o:
                            o.write(with_gain(f.read(), g, u))
                        for d in delays:
                            jobs[pool.submit(run, a.sim, scen, d, a.observer, tmp)] = (g, u, c, d)
            for i, fut in enumerate(concurrent.futures.as_completed(jobs), 1):
                try:
                    res[jobs[fut]] = fut.result()
                except RuntimeError as e:
                    print(f"error: {e}", file=sys.stderr)
                    return None
                if sys.stderr.isatty() or i % max(1, len(jobs) // 10) == 0 or i == len(jobs):  # CI logs: every 10 %
                    print(f"delay_margin: {i}/{len(jobs)} runs", file=sys.stderr, end="\r" if sys.stderr.isatty() else "\n")
    rated = a.valve_update_periods is not None  # a column for the update rate
    lines = ["| force-loop gain 1/s | " + ("valve update every (periods) | " if rated else "") + "case | " +
             " | ".join(f"{d:g} ms" for d in delays) + " | margin (both cases) |",
             "|---|" + ("---|" if rated else "") + "---|" + "---|" * len(delays) + "---|"]
    violations = lambda s: sum(s[f"bound_violations_{e}"] for e in ("n", "t", "phi"))
    for g in gains:
        for u in updates:
            kept = [d for d in delays if all(violations(res[g, u, c, d]) == 0 for c in CASES)]
            margin = 0.0
            for d in delays:  # the largest delay up to which every one of the grid keeps every bound
                if d not in kept:
                    break
                margin = d
            for c in CASES:
                cells = []
                for d in delays:
                    s = res[g, u, c, d]
                    v = violations(s)
                    cells.append(f"{s['max_abs_eps_n'] * 1e3:.2f}" + (f" ({v})" if v else ""))
                tail = (f"{margin:g} ms" if kept and kept[0] == delays[0] else "none") if c == 1 else ""
                lead = f"| {g:g} | " + (f"{u} | " if rated else "")
                lines.append(lead + f"{c} | " + " | ".join(cells) + f" | {tail} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())
