#!/usr/bin/python3
"""Writes BENCHMARKS.md from the raw measurements of tools/benchmarks/run.sh.

Every number in the report comes from the files in --raw, measured in that one run; the
targets are the performance issue's. tools/benchmarks/notes.md (what was profiled and fixed,
and what remains and why) is appended as written. Exit code 2 when a raw file is missing or bad.
"""
import argparse
import csv
import json
import os
import re
import statistics
import sys

CAN_IO = {"sendto", "sendmsg", "sendmmsg", "recvfrom", "recvmsg", "recvmmsg", "poll", "ppoll", "read", "write"}
CLOCK = {"clock_nanosleep", "clock_gettime"}
# The history's columns, in order: name -> what it is. One row per full run of run.sh.
HISTORY_COLUMNS = {
    "commit": "the commit measured (with local changes marked)",
    "date": "UTC",
    "machine": "CPU model and count",
    "quick": "1: a --quick run (not to quote)",
    "period_median_us": "whole period, Google Benchmark median",
    "period_p999_us": "whole period p99.9, the better of plain and SCHED_FIFO",
    "e2e_udp_p50_us": "encoder frame -> valve frame on the UDP bus, real time",
    "e2e_udp_p99_us": "the same, p99",
    "udp_rtt_p50_us": "bare UDP ping-pong round trip between two processes",
    "udp_rtt_p99_us": "the same, p99",
    "lockstep_rtf": "lockstep bench on the UDP bus, real-time factor",
    "inprocess_rtf": "excavator_sim, real-time factor",
    "plant_rtf": "MuJoCo + hydraulics alone, real-time factor",
    "bus_load_pct": "DBC bus load, periodic + events",
    "replay_s": "seconds to replay a 60 s log",
    "missed_periods": "missed deadlines of the loop over the timing chunks",
    "wake_p99_ratio": "loop wake-up p99 / cyclictest's, median over chunks",
}
IDS = {"SYNC": 128, "ENC_BOOM": 385, "ENC_ARM": 386, "ENC_BUCKET": 387, "VALVE_STATUS": 401, "VALVE_CMD": 513}


class RawError(Exception):
    pass


def read(raw, name, required=True):
    path = os.path.join(raw, name)
    if not os.path.exists(path):
        if required:
            raise RawError(f"{path}: missing (did tools/benchmarks/run.sh finish?)")
        return None
    with open(path) as f:
        return f.read()


def read_json(raw, name, required=True):
    text = read(raw, name, required)
    if text is None:
        return None
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise RawError(f"{os.path.join(raw, name)}: not JSON ({e})") from e


def us(x):
    return f"{x * 1e6:.1f} µs"


def verdict(ok):
    return "met" if ok else "**missed**"


def gbench_medians(g):
    """name -> (median ns, coefficient of variation or None)."""
    med, cv, single = {}, {}, {}
    for b in g["benchmarks"]:
        scale = {"ns": 1.0, "us": 1e3, "ms": 1e6, "s": 1e9}[b.get("time_unit", "ns")]
        if b.get("run_type") == "aggregate":
            if b["aggregate_name"] == "median":
                med[b["run_name"]] = b["real_time"] * scale
            elif b["aggregate_name"] == "cv":
                cv[b["run_name"]] = b["real_time"]
        else:
            single.setdefault(b.get("run_name", b["name"]), b["real_time"] * scale)
    if not med:
        med = single
    return {k: (v, cv.get(k)) for k, v in med.items()}


def histogram_quantile(hist, q, total=None):
    """hist: {latency_us: count}; the smallest latency with at least q of the samples at or below.
    total: all samples, when some fell past the histogram (cyclictest's overflows)."""
    items = sorted((int(k), v) for k, v in hist.items())
    total = total or sum(v for _, v in items)
    acc = 0
    for k, v in items:
        acc += v
        if acc >= q * total:
            return k * 1e-6
    return items[-1][0] * 1e-6 if items else float("nan")


def strace_per_thread(text):
    counts = {}
    for line in text.splitlines():
        m = re.match(r"^(\d+)\s+([a-z_0-9]+)\((.*)", line)
        if not m:
            continue  # resumed halves, signals, exits
        tid, call, args = int(m.group(1)), m.group(2), m.group(3)
        kind = call
        if call in ("read", "write"):
            fd = re.match(r"\d+<([^>]*)>", args)
            kind = f"{call}({'socket' if fd and fd.group(1).startswith(('socket:', 'UDP', 'CAN')) else fd.group(1) if fd else '?'})"
        counts.setdefault(tid, {}).setdefault(kind, 0)
        counts[tid][kind] += 1
    return counts


def e2e_latencies(log):
    """Per period: VALVE_CMD's time minus the last of that period's four inputs (candump -L)."""
    lat, incomplete = [], 0
    inputs = {IDS["ENC_BOOM"], IDS["ENC_ARM"], IDS["ENC_BUCKET"], IDS["VALVE_STATUS"]}
    seen, last_in = set(), None
    for line in log.splitlines():
        m = re.match(r"^\((\d+\.\d+)\)\s+\S+\s+([0-9A-Fa-f]+)#", line)
        if not m:
            continue
        t, fid = float(m.group(1)), int(m.group(2), 16)
        if fid == IDS["SYNC"]:
            seen, last_in = set(), None
        elif fid in inputs:
            seen.add(fid)
            last_in = t
        elif fid == IDS["VALVE_CMD"]:
            if seen == inputs:
                lat.append(t - last_in)
            else:
                incomplete += 1
    return lat, incomplete


def quantiles(v):
    v = sorted(v)
    if not v:
        return None
    at = lambda q: v[min(len(v) - 1, int(q * (len(v) - 1)))]  # noqa: E731
    return {"n": len(v), "p50": at(0.5), "p99": at(0.99), "max": v[-1]}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--raw", default="out/benchmarks/raw", help="run.sh's raw folder (default: out/benchmarks/raw)")
    ap.add_argument("--output", default="BENCHMARKS.md", help="the report (default: BENCHMARKS.md)")
    ap.add_argument("--history", help="CSV to append this run's key figures to; its plot goes beside it (.png)")
    ap.add_argument("--no-append", action="store_true",
                    help="with --history: show the history as it is, without this run (to rewrite a report from its raw files)")
    a = ap.parse_args()
    try:
        md, figures = build(a.raw)
        if a.history:
            rows = read_history(a.history) if a.no_append else append_history(a.history, figures)
            md += history_section(rows, a.history, a.output)
    except (RawError, HistoryError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    with open(a.output, "w") as f:
        f.write(md)
    return 0


class HistoryError(Exception):
    pass


def read_history(path):
    """Every row of the history; none for a missing or empty file. Another header is refused."""
    if not (os.path.exists(path) and os.path.getsize(path) > 0):
        return []
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        if reader.fieldnames != list(HISTORY_COLUMNS):
            raise HistoryError(f"{path}: header is {reader.fieldnames}, expected {list(HISTORY_COLUMNS)}")
        return list(reader)


def append_history(path, figures):
    """Appends one row; returns every row. A file whose header is not HISTORY_COLUMNS is refused."""
    rows = read_history(path)
    row = {k: ("" if figures.get(k) is None else figures[k]) for k in HISTORY_COLUMNS}
    rows.append({k: str(v) for k, v in row.items()})
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(HISTORY_COLUMNS), lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    plot_history(rows, os.path.splitext(path)[0] + ".png")
    return rows


PLOTTED = [("period_median_us", "whole period median, µs", 1.0), ("e2e_udp_p99_us", "end to end p99, UDP bus, µs", 100.0),
           ("lockstep_rtf", "lockstep bench, x real time", 20.0), ("inprocess_rtf", "in-process runner, x real time", 50.0)]


def plot_history(rows, png):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(len(PLOTTED), 1, figsize=(8, 2.2 * len(PLOTTED)), sharex=True)
    x = list(range(len(rows)))
    for ax, (key, label, target) in zip(axes, PLOTTED):
        pts = [(i, float(r[key])) for i, r in zip(x, rows) if r.get(key)]
        ax.plot([p[0] for p in pts], [p[1] for p in pts], "o-")
        ax.axhline(target, color="tab:red", linestyle="--", linewidth=1, label=f"target {target:g}")
        ax.set_ylabel(label, fontsize=8)
        ax.legend(fontsize=7, loc="best")
        ax.grid(alpha=0.3)
    axes[-1].set_xticks(x)
    axes[-1].set_xticklabels([f"{r['commit'].split()[0]}\n{r['date'][:10]}" + (" (quick)" if r["quick"] == "1" else "")
                              for r in rows], fontsize=7)
    fig.suptitle("tools/benchmarks/run.sh, one point per run (this machine is noisy: compare with care)", fontsize=9)
    fig.tight_layout()
    fig.savefig(png, dpi=90)
    plt.close(fig)


def history_section(rows, history, output):
    rel = os.path.relpath(os.path.abspath(history), os.path.dirname(os.path.abspath(output)))
    cols = ["commit", "date"] + [k for k, _, _ in PLOTTED] + ["udp_rtt_p50_us"]
    out = ["## History", "",
           f"Every full run appends its key figures to [`{rel}`]({rel}) (columns: tools/benchmarks/report.py, "
           f"`HISTORY_COLUMNS`); the figure plots them run by run. The last {min(10, len(rows))} of {len(rows)}:", "",
           f"![history]({os.path.splitext(rel)[0]}.png)", "",
           "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    out += ["| " + " | ".join(r.get(c, "") for c in cols) + " |" for r in rows[-10:]]
    return "\n".join(out) + "\n"


def build(raw):
    machine = dict(line.split("=", 1) for line in read(raw, "machine.txt").splitlines() if "=" in line)
    quick = machine.get("quick") == "1"
    g = gbench_medians(read_json(raw, "gbench.json"))
    cq = read_json(raw, "cycle_quantiles.json")
    cq_rt = read_json(raw, "cycle_quantiles_rt.json", required=False)
    chunks = []  # (cyclictest thread 0 or None, our loop summary), alternating chunks of the same length
    k = 1
    while os.path.exists(os.path.join(raw, f"loop_{k}.json")):
        c = read_json(raw, f"cyclictest_{k}.json", required=False)
        chunks.append((c["thread"]["0"] if c else None, read_json(raw, f"loop_{k}.json")))
        k += 1
    if not chunks:
        raise RawError(f"{raw}/loop_1.json: missing (did tools/benchmarks/run.sh finish?)")
    threads = strace_per_thread(read(raw, "strace.txt"))
    strace_c = read(raw, "strace_c.txt", required=False) or ""
    noalloc = read(raw, "no_allocation.txt")
    lock = read_json(raw, "lockstep/case1_proposed.json")
    inproc = read_json(raw, "inprocess/case1_proposed.json")
    busload = read(raw, "busload.txt")
    replay = read(raw, "replay.txt")
    rss = read_json(raw, "rss.json")
    rt_bench = read_json(raw, "e2e_udp.bench/case1_proposed.json")
    lat_udp, inc_udp = e2e_latencies(read(raw, "e2e_udp.log"))
    vcan_log = read(raw, "e2e_vcan.log", required=False)
    lat_vcan = e2e_latencies(vcan_log) if vcan_log else None
    perf_top = read(raw, "perf_top.txt", required=False)
    ping = read_json(raw, "pingpong.json")
    lock_text = read(raw, "lockstep.txt")

    rows = []  # (item, target, measured, verdict)
    whole = g["BM_WholeCycle"][0]
    rows.append(("Whole period (decode + E2E + estimate + control + encode), median", "≤ 1 µs",
                 f"{whole / 1e3:.2f} µs (Google Benchmark); {cq['p50_ns'] / 1e3:.2f} µs one by one", verdict(whole <= 1000)))
    p999 = cq["p999_ns"] if not cq_rt else min(cq["p999_ns"], cq_rt["p999_ns"])
    rows.append(("Whole period p99.9", "≤ 5 µs",
                 f"{cq['p999_ns'] / 1e3:.1f} µs" + (f"; SCHED_FIFO, pinned: {cq_rt['p999_ns'] / 1e3:.1f} µs" if cq_rt else ""),
                 verdict(p999 <= 5000)))
    fixed, dyn = g["BM_ContouringLaw_FixedSize"][0], g["BM_ContouringLaw_DynamicEigen"][0]
    rows.append(("Contouring law, dynamic Eigen / fixed-size", "≥ 10x", f"{dyn / fixed:.1f}x ({dyn:.0f} / {fixed:.0f} ns)",
                 verdict(dyn / fixed >= 10)))
    ct_ok = all(c is not None for c, _ in chunks)
    # Whole-run figures: cyclictest's histograms summed; ours from each chunk's own histogram.
    ct_hist, ct_cycles = {}, 0
    for c, _ in chunks:
        if c:
            for key, v in c["histogram"].items():
                ct_hist[key] = ct_hist.get(key, 0) + v
            ct_cycles += c.get("cycles", 0)
    ct_p99 = histogram_quantile(ct_hist, 0.99, ct_cycles) if ct_ok else float("nan")
    ratios = [lp["wake_latency_p99_s"] / histogram_quantile(c["histogram"], 0.99, c.get("cycles"))
              for c, lp in chunks if c]
    ratio = statistics.median(ratios) if ratios else float("nan")
    loop = {"cycles": sum(lp["cycles"] for _, lp in chunks), "missed_periods": sum(lp["missed_periods"] for _, lp in chunks)}
    rows.append(("1 kHz loop wake-up latency p99, ours / cyclictest (median over alternating chunks)", "≤ 1.2x",
                 f"{ratio:.2f}x (chunks: {', '.join(f'{r:.2f}' for r in ratios)})" if ct_ok else "cyclictest did not run",
                 verdict(ct_ok and ratio <= 1.2)))
    ct_late = sum(v for key, v in ct_hist.items() if int(key) >= 1000) + (ct_cycles - sum(ct_hist.values()))
    rows.append(("Missed deadlines of our loop", "0 on an idle machine",
                 f"{loop['missed_periods']} in {loop['cycles']} periods (cyclictest, same spells: {ct_late} wake-ups "
                 "1 ms or more late)", verdict(loop["missed_periods"] == 0)))
    loop_tid = max(threads, key=lambda t: threads[t].get("clock_nanosleep", 0)) if threads else None
    loop_calls = threads.get(loop_tid, {})
    def allowed(k):
        return k in CLOCK or (k in CAN_IO and k not in ("read", "write")) or k in ("read(socket)", "write(socket)")
    other = sorted(k for k in loop_calls if not allowed(k))
    rows.append(("Syscalls of the loop thread", "CAN I/O and clock_nanosleep only",
                 ", ".join(f"{k} {v}" for k, v in sorted(loop_calls.items(), key=lambda kv: -kv[1])) or "none traced",
                 verdict(bool(loop_calls) and not other)))
    alloc_ok = "[  PASSED  ]" in noalloc and "FAILED" not in noalloc
    rows.append(("Heap allocations in the running loop", "0", "0 (test_loop_no_allocation passed)" if alloc_ok else "the test failed",
                 verdict(alloc_ok)))
    q = quantiles(lat_udp)
    rtt50, rtt99 = ping["rtt_p50_ns"] * 1e-9, ping["rtt_p99_ns"] * 1e-9
    rows.append(("End to end, encoder frame -> valve frame, UDP bus, p99", "≤ 100 µs",
                 (f"p50 {us(q['p50'])}, p99 {us(q['p99'])}, max {us(q['max'])} ({q['n']} periods); "
                  f"ratio to a bare UDP round trip (below): p50 {q['p50'] / rtt50:.1f}x, p99 {q['p99'] / rtt99:.1f}x")
                 if q else "no periods",
                 verdict(bool(q) and q["p99"] <= 100e-6)))
    rows.append(("Bare UDP ping-pong between two processes (ppoll + recv, no hub, no work), round trip: the floor", "report",
                 f"p50 {us(rtt50)}, p99 {us(rtt99)}, max {us(ping['rtt_max_ns'] * 1e-9)} ({ping['round_trips']} round trips, "
                 f"{ping['bytes']} bytes)", "reported"))
    if lat_vcan is not None:
        qv = quantiles(lat_vcan[0])
        rows.append(("End to end on kernel vcan0 (qemu VM, emulated: not a target)", "report",
                     f"p50 {us(qv['p50'])}, p99 {us(qv['p99'])}, max {us(qv['max'])} ({qv['n']} periods)" if qv else "no periods",
                     "reported"))
    step = g["BM_PlantStep_Hydraulic"][0]
    rows.append(("Plant alone (MuJoCo + hydraulics), real-time factor", "≥ 20x", f"{1e5 / step:.1f}x ({step / 1e3:.2f} µs per 0.1 ms step)",
                 verdict(1e5 / step >= 20)))
    lock_rtf = lock["simulated_s"] / lock["wall_s"]
    lk = lockstep_counts(lock_text)
    floor_rtf = 1e-3 / (2 * rtt50)  # a period is two round trips through the hub: controller -> plant -> controller
    rows.append(("Lockstep bench (two processes on the UDP bus), real-time factor", "≥ 20x",
                 f"{lock_rtf:.1f}x ({lock['wall_s']:.2f} s wall for {lock['simulated_s']:.0f} s); per period "
                 f"{lk['datagrams'] / lk['periods']:.2f} datagrams into the hub, wake-ups: controller {lk['controller']:.2f}, "
                 f"plant {lk['plant']:.2f}; two bare round trips a period alone allow {floor_rtf:.1f}x",
                 verdict(lock_rtf >= 20)))
    inproc_rtf = inproc["simulated_s"] / inproc["wall_s"]
    rows.append(("In-process runner (excavator_sim: the same frames on an in-memory bus), real-time factor", "≥ 50x",
                 f"{inproc_rtf:.1f}x ({inproc['wall_s']:.2f} s wall for {inproc['simulated_s']:.0f} s)", verdict(inproc_rtf >= 50)))
    plant = rt_bench["bench"]["plant"]
    rows.append(("Real-time plant: its 0.1 ms step without overrun", "longest catch-up ≤ 1 period",
                 f"longest catch-up {plant['longest_stall_s'] * 1e3:.1f} ms, SYNCs late > 0.5 ms: {plant['late_syncs']}",
                 verdict(plant["longest_stall_s"] <= 1e-3)))
    # The target covers the periodic messages and the event messages at their minimum gap.
    m = re.search(r"periodic \+ events ([0-9.]+)\s*%", busload)
    load = float(m.group(1)) if m else float("nan")
    rows.append(("Bus load from the DBC at 1 Mbit/s, worst-case stuffing, periodic + event messages", "≤ 60 %",
                 f"{load:.2f} %", verdict(load <= 60)))
    m = re.search(r"median ([0-9.]+) s for ([0-9.]+) s of log", replay)
    rep = float(m.group(1)) if m else float("nan")
    rows.append(("Replay of a 60 s log", "≤ 1 s", f"{rep:.3f} s (median)" if m else "not measured", verdict(rep <= 1.0)))
    for role in ("controller", "plant"):
        p = rss.get(role)
        if not p or not p["samples"]:
            rows.append((f"Peak RSS, {role}", "report", "not sampled", "**missed**"))
            continue
        s = p["samples"]
        rows.append((f"Peak RSS, {role}", "report", f"{p['hwm_kib'] / 1024:.1f} MiB (VmHWM)", "reported"))
        if role == "controller":
            warm = [r for t, r in s if t >= min(10.0, s[-1][0] / 2)] or [s[-1][1]]
            grow = warm[-1] - warm[0]
            rows.append(("Controller RSS growth over the run (after 10 s of warm-up)", "none",
                         f"{grow:+d} KiB from {warm[0] / 1024:.1f} MiB over {s[-1][0]:.0f} s ({len(s)} samples)", verdict(grow <= 0)))

    out = ["# Benchmarks", ""]
    if quick:
        out += ["**Quick run (`--quick`, seconds per item): a smoke test, not the numbers to quote.**", ""]
    out += [f"Measured {machine.get('date')} at commit {machine.get('commit')}, all in one run of "
            "`bash tools/benchmarks/run.sh` (about 15 minutes; raw files in `out/benchmarks/raw/`). "
            "This machine is a shared 2-vCPU VM and noisy: medians and ratios are taken side by side in "
            "the same run; compare runs with care.", "",
            f"Machine: {machine.get('cpu')}, {machine.get('cpus')} CPUs, Linux {machine.get('kernel')}, "
            f"{machine.get('os')}, {machine.get('compiler')}, build {machine.get('build')}.", "",
            "## Targets", "", "| item | target | measured | |", "|---|---|---|---|"]
    out += [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in rows]
    out += ["", "## Function level (Google Benchmark, median of the repetitions)", "",
            "| benchmark | median | CV |", "|---|---|---|"]
    for name, (t, cv) in g.items():
        out.append(f"| {name} | {t:.1f} ns | {'' if cv is None else f'{100 * cv:.1f} %'} |")
    out += ["", "Per period, one by one (`cycle_quantiles`, the clock reads included, about "
            f"{cq['clock_p50_ns']:.0f} ns):", "", "| run | periods | p50 | p99 | p99.9 | max |", "|---|---|---|---|---|---|"]
    for label, c in (("normal scheduling", cq), ("SCHED_FIFO 80, pinned", cq_rt)):
        if c:
            out.append(f"| {label} | {c['cycles']} | {c['p50_ns'] / 1e3:.2f} µs | {c['p99_ns'] / 1e3:.2f} µs "
                       f"| {c['p999_ns'] / 1e3:.2f} µs | {c['max_ns'] / 1e3:.1f} µs |")
    out += ["", "## Loop timing (same interval 1 ms, CLOCK_MONOTONIC absolute clock_nanosleep, CPU, SCHED_FIFO 80, mlockall)", "",
            f"{len(chunks)} alternating chunks: cyclictest, then our loop (excavator_controller alone, disarmed, no plant), "
            "each for the same time. cyclictest does not skip a late period; our loop does (a missed deadline).", "",
            "| chunk | cyclictest p50 | p99 | max | our loop p50 | p99 | max | missed | p99 ratio |",
            "|---|---|---|---|---|---|---|---|---|"]
    for n, (c, lp) in enumerate(chunks, 1):
        if c:
            cp50, cp99 = histogram_quantile(c["histogram"], 0.5, c.get("cycles")), histogram_quantile(c["histogram"], 0.99, c.get("cycles"))
            cells = f"{us(cp50)} | {us(cp99)} | {c.get('max', 0)} µs"
            r = f"{lp['wake_latency_p99_s'] / cp99:.2f}x"
        else:
            cells, r = "did not run | | ", ""
        out.append(f"| {n} | {cells} | {us(lp['wake_latency_p50_s'])} | {us(lp['wake_latency_p99_s'])} "
                   f"| {us(lp['wake_latency_max_s'])} | {lp['missed_periods']} | {r} |")
    edges = list(chunks[0][1].get("wake_latency_below_us", {}).keys())
    if edges and ct_ok:
        ours_below = [sum(lp["wake_latency_below_us"][e] for _, lp in chunks) for e in edges]
        ours_n = sum(lp["cycles"] for _, lp in chunks)
        out += ["", "Wake-up latency histogram over all chunks, share of periods below each edge (cyclictest's 1 µs "
                "bins; ours from the loop's own histogram, 0.1 µs bins to 1 ms, 10 µs beyond):", "",
                "| below | " + " | ".join(f"{e} µs" for e in edges) + " |", "|---|" + "---|" * len(edges),
                "| cyclictest | " + " | ".join(
                    f"{100 * sum(v for key, v in ct_hist.items() if int(key) < int(e)) / ct_cycles:.2f} %" for e in edges) + " |",
                "| our loop | " + " | ".join(f"{100 * n / ours_n:.2f} %" for n in ours_below) + " |"]
    ex = chunks[0][1]
    out += ["", f"Our loop's own work per period (chunk 1): p50 {us(ex['exec_time_p50_s'])}, p99 {us(ex['exec_time_p99_s'])}, "
            f"max {us(ex['exec_time_max_s'])} (a period without answers waits for them up to its sample window).", ""]
    out += ["## System calls of the running controller, per thread (strace -f, after start-up)", "",
            "| thread | calls |", "|---|---|"]
    for tid, calls in sorted(threads.items(), key=lambda kv: -sum(kv[1].values())):
        tag = " (the loop)" if tid == loop_tid else ""
        out.append(f"| {tid}{tag} | " + ", ".join(f"{k} {v}" for k, v in sorted(calls.items(), key=lambda kv: -kv[1])) + " |")
    if strace_c.strip():
        out += ["", "`strace -c -f` over the same span:", "", "```", strace_c.strip(), "```"]
    out += ["", "## End to end", "",
            "A recorder on the bus (canrecord) stamps every frame as it arrives; per period the latency is the "
            "valve command's stamp minus the last of the period's four inputs (three encoders, valve status). "
            f"Real-time bench, Case 1, proposed. Periods whose inputs were not all on the bus before the command: "
            f"{inc_udp} (UDP)" + (f", {lat_vcan[1]} (vcan)" if lat_vcan else "") + ".", ""]
    if perf_top:
        out += ["## Profile of the whole period (perf, self time)", "", "```", perf_top.rstrip(), "```", ""]
    notes = os.path.join(os.path.dirname(os.path.abspath(__file__)), "notes.md")
    if os.path.exists(notes):
        with open(notes) as f:
            out += [f.read().rstrip(), ""]
    r2 = lambda v: None if v is None or v != v else round(v, 2)  # noqa: E731
    figures = {
        "commit": machine.get("commit"), "date": machine.get("date"),
        "machine": f"{machine.get('cpu')} x{machine.get('cpus')}", "quick": 1 if quick else 0,
        "period_median_us": r2(whole / 1e3), "period_p999_us": r2(p999 / 1e3),
        "e2e_udp_p50_us": r2(q["p50"] * 1e6) if q else None, "e2e_udp_p99_us": r2(q["p99"] * 1e6) if q else None,
        "udp_rtt_p50_us": r2(rtt50 * 1e6), "udp_rtt_p99_us": r2(rtt99 * 1e6),
        "lockstep_rtf": r2(lock_rtf), "inprocess_rtf": r2(inproc_rtf), "plant_rtf": r2(1e5 / step),
        "bus_load_pct": r2(load), "replay_s": None if rep != rep else round(rep, 3),
        "missed_periods": loop["missed_periods"], "wake_p99_ratio": r2(ratio),
    }
    return "\n".join(out) + "\n", figures


def lockstep_counts(text):
    """The lockstep bench's own counts (run not --quiet): periods, the hub's datagrams, wake-ups."""
    def find(pattern):
        m = re.search(pattern, text)
        if not m:
            raise RawError(f"lockstep.txt: no line matching {pattern!r} (was the bench run without --quiet?)")
        return m.group(1)
    return {"periods": int(find(r"excavator_bench: (\d+) periods joined")),
            "datagrams": int(find(r"\[udp_bus_hub\] total: .*?rx_datagrams (\d+)")),
            "controller": float(find(r"wake-ups of the loop thread: \d+ voluntary context switches \(([\d.]+) per period\)")),
            "plant": float(find(r"\[excavator_plant\]\s+wake-ups: \d+ voluntary context switches \(([\d.]+) per SYNC"))}


if __name__ == "__main__":
    sys.exit(main())
