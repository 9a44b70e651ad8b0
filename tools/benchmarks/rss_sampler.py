#!/usr/bin/python3
"""Samples the resident memory of a bench's controller and plant processes until the bench exits.

Follows the children of --until-exit PID whose names start with excavator_contr / excavator_plant
(the kernel keeps 15 characters), reads VmRSS and VmHWM from /proc every --interval seconds, and
prints one JSON object: per process the samples (s since start, KiB) and the last VmHWM seen.
"""
import argparse
import json
import os
import sys
import time

NAMES = {"excavator_contr": "controller", "excavator_plant": "plant"}


def status(pid):
    out = {}
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                k, _, v = line.partition(":")
                out[k] = v.strip()
    except OSError:
        return None
    return out


def children(ppid):
    found = {}
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            with open(f"/proc/{d}/stat") as f:
                stat = f.read()
        except OSError:
            continue
        name = stat[stat.index("(") + 1:stat.rindex(")")]
        parent = int(stat[stat.rindex(")") + 2:].split()[1])
        if parent == ppid and name in NAMES:
            found[NAMES[name]] = int(d)
    return found


def kib(s):
    return int(s.split()[0]) if s else None


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--until-exit", type=int, required=True, help="the bench's PID")
    ap.add_argument("--interval", type=float, default=1.0, help="seconds between samples (default 1)")
    a = ap.parse_args()
    if a.interval <= 0:
        print("error: --interval must be > 0", file=sys.stderr)
        return 2
    t0 = time.monotonic()
    procs = {}
    while True:
        bench = status(a.until_exit)
        if bench is None or bench.get("State", "").startswith("Z"):  # gone, or exited and not yet reaped
            break
        for role, pid in children(a.until_exit).items():
            p = procs.setdefault(role, {"pid": pid, "samples": [], "hwm_kib": None})
            st = status(pid)
            if st and "VmRSS" in st:
                p["samples"].append([round(time.monotonic() - t0, 2), kib(st["VmRSS"])])
                p["hwm_kib"] = kib(st.get("VmHWM"))
        time.sleep(a.interval)
    json.dump(procs, sys.stdout)
    print()
    return 0 if procs else 1


if __name__ == "__main__":
    sys.exit(main())
