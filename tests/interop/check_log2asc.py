#!/usr/bin/python3
"""Our candump -L log through can-utils' log2asc (Debian can-utils 2020.11): Vector ASC out,
and back with asc2log, whose candump -L lines come from can-utils' own writer.

log2asc -I ours.log -O out.asc vcan0 vcan1 must exit 0 and write the 3 header lines and one line
per frame, each with the frame's time (relative to the first line, to the microsecond), channel
(1 vcan0, 2 vcan1), id ('x' suffix when extended) and data:
  classic   "<t> <ch>  <ID>[x]  Rx   d <dlc> <bytes>"     remote  "... Rx   r <dlc>"
  CAN FD    "<t> CANFD <ch> Rx <ID>[x] <brs> <esi> <dlc hex> <len> <bytes> 130000 130 <flags> 0 0 0 0 0"
            (flags: 0x1000 FDF, 0x2000 BRS, 0x4000 ESI; 130000/130 are fixed dummies)
  error     "<t> <ch>  ErrorFrame"
What this log2asc cannot carry: an error frame's class and data (only "ErrorFrame" is written);
frame durations and bit counts (fixed dummies); and interfaces not named on its command line
(those frames are dropped, checked below).
asc2log then writes the ASC back as a candump log with can-utils' own sprint_canframe: every
frame token must be byte for byte ours (error frames come back as 20000080#0000000000000000).

Usage: check_log2asc.py --sample CANLOG_SAMPLE
"""
import argparse
import sys

sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, __import__("os").path.dirname(__file__))
from interop_common import Check, cleanup, dump, main_wrapper, require_tool, run, workdir  # noqa: E402

FD_LEN_TO_DLC = {0: 0, 1: 1, 2: 2, 3: 3, 4: 4, 5: 5, 6: 6, 7: 7, 8: 8, 12: 9, 16: 10, 20: 11, 24: 12, 32: 13, 48: 14, 64: 15}


def asc_us(text):
    whole, frac = text.split(".")
    assert len(frac) == 6, text
    return int(whole) * 1000000 + int(frac)


def parse_id(tok):
    ext = tok.endswith("x")
    return int(tok[:-1] if ext else tok, 16), ext


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sample", required=True)
    args = ap.parse_args()
    log2asc = require_tool("log2asc", "can-utils")

    tmp = workdir("log2asc")
    chk = Check("log2asc")
    log, asc = f"{tmp}/ours.log", f"{tmp}/ours.asc"
    run([args.sample, "write", log, f"{tmp}/ours.pcap"])
    ours = dump(args.sample, log)
    run([log2asc, "-I", log, "-O", asc, "vcan0", "vcan1"])
    with open(asc) as f:
        lines = f.read().splitlines()

    chk.same("header line 2", lines[1] if len(lines) > 1 else None, "base hex  timestamps absolute", "log2asc")
    chk.same("header line 3", lines[2] if len(lines) > 2 else None, "no internal events logged", "log2asc")
    body = lines[3:]
    chk.same("lines after the header (one per frame)", len(ours), len(body), "log2asc")
    channel = {"vcan0": 1, "vcan1": 2}
    t0 = ours[0]["timestamp_us"]
    counts = {"classic": 0, "remote": 0, "fd": 0, "error": 0}
    for k, (o, line) in enumerate(zip(ours, body)):
        w = f"frame {k} ({line.strip()[:70]!r})"
        tok = line.split()
        chk.same(f"{w} time", o["timestamp_us"] - t0, asc_us(tok[0]), "log2asc")
        data = bytes.fromhex(o["data"])
        if o["error"]:
            counts["error"] += 1
            chk.same(f"{w} error frame", [channel[o["interface"]], "ErrorFrame"], [int(tok[1]), tok[2]] if len(tok) > 2 else tok,
                     "log2asc")
            chk.same(f"{w} nothing after ErrorFrame", len(tok), 3, "log2asc")
        elif o["fd"]:
            counts["fd"] += 1
            chk.same(f"{w} CANFD", tok[1], "CANFD", "log2asc")
            chk.same(f"{w} channel", channel[o["interface"]], int(tok[2]), "log2asc")
            chk.same(f"{w} direction", "Rx", tok[3], "log2asc")
            chk.same(f"{w} id", (o["id"], o["extended"]), parse_id(tok[4]), "log2asc")
            chk.same(f"{w} brs esi", (int(o["brs"]), int(o["esi"])), (int(tok[5]), int(tok[6])), "log2asc")
            chk.same(f"{w} dlc", FD_LEN_TO_DLC[o["len"]], int(tok[7], 16), "log2asc")
            chk.same(f"{w} length", o["len"], int(tok[8]), "log2asc")
            n = o["len"]
            chk.same(f"{w} data", data, bytes(int(b, 16) for b in tok[9:9 + n]), "log2asc")
            flags = 0x1000 | (0x2000 if o["brs"] else 0) | (0x4000 if o["esi"] else 0)
            chk.same(f"{w} trailer", ["130000", "130", f"{flags:X}", "0", "0", "0", "0", "0"], tok[9 + n:], "log2asc")
        else:
            counts["remote" if o["rtr"] else "classic"] += 1
            chk.same(f"{w} channel", channel[o["interface"]], int(tok[1]), "log2asc")
            chk.same(f"{w} id", (o["id"], o["extended"]), parse_id(tok[2]), "log2asc")
            chk.same(f"{w} direction", "Rx", tok[3], "log2asc")
            chk.same(f"{w} kind", "r" if o["rtr"] else "d", tok[4], "log2asc")
            chk.same(f"{w} dlc", o["len"], int(tok[5], 16), "log2asc")
            chk.same(f"{w} data", b"" if o["rtr"] else data, bytes(int(b, 16) for b in tok[6:]), "log2asc")
        chk.compared += 1

    # Only the interfaces named are converted.
    only0 = f"{tmp}/vcan0.asc"
    run([log2asc, "-I", log, "-O", only0, "vcan0"])
    with open(only0) as f:
        n0 = len(f.read().splitlines()) - 3
    chk.same("frames converted with only vcan0 named", sum(1 for o in ours if o["interface"] == "vcan0"), n0, "log2asc")

    # Back with asc2log: can-utils' own candump writer (lib.c fprint_canframe) must print every
    # frame token as ours did; the ASC cannot keep error classes, absolute time (asc2log cannot
    # read log2asc's locale-dependent "date" line and takes the current time) or interface names.
    asc2log = require_tool("asc2log", "can-utils")
    back = f"{tmp}/back.log"
    run([asc2log, "-I", asc, "-O", back])
    with open(back) as f:
        back_lines = f.read().splitlines()
    with open(log) as f:
        our_lines = f.read().splitlines()
    chk.same("asc2log lines", len(our_lines), len(back_lines), "asc2log")
    same_text = 0
    b0 = asc_us(back_lines[0].split()[0][1:-1]) if back_lines else 0
    for k, (mine, theirs) in enumerate(zip(our_lines, back_lines)):
        o, t = mine.split(), theirs.split()
        w = f"asc2log line {k + 1} ({theirs!r})"
        chk.same(f"{w} time since the first", ours[k]["timestamp_us"] - t0, asc_us(t[0][1:-1]) - b0, "asc2log")
        chk.same(f"{w} interface", f"can{channel[o[1]] - 1}", t[1], "asc2log")
        want = "20000080#0000000000000000" if ours[k]["error"] else o[2]  # ASC "ErrorFrame" comes back so
        chk.same(f"{w} frame as can-utils prints it", want, t[2], "asc2log")
        # asc2log marks frames " R" (received), error frames not at all.
        chk.same(f"{w} direction mark", None if ours[k]["error"] else "R", t[3] if len(t) > 3 else None, "asc2log")
        same_text += o[2] == t[2]
    theirs_read = dump(args.sample, back)
    chk.same("our reader reads asc2log's output (with its ' R' marks)", len(ours), len(theirs_read), "frames")

    print(f"log2asc: {len(ours)} frames in, {len(body)} ASC lines out: {counts}; error frames as bare 'ErrorFrame' "
          f"(class and data lost); with only vcan0 named {n0} lines ({len(ours) - n0} vcan1 frames dropped)")
    print(f"asc2log: {len(back_lines)} lines back; {same_text} frame tokens byte-identical to ours "
          f"(the other {len(back_lines) - same_text}: error frames, as 20000080#0000000000000000)")
    code = chk.finish(f"{chk.compared} frames compared")
    cleanup(tmp, code == 0)
    return code


if __name__ == "__main__":
    main_wrapper(main)
