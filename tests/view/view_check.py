#!/usr/bin/python3
"""Judges what view_page.mjs saw in the browser against the bus, decoded by canmatrix.

  live  OUT BLACKBOX DBC          every sample the page displayed equals, signal for signal, the
                                  controller's CTRL_TELEMETRY frame of that cycle in its black box
                                  (canmatrix's decode); the displayed values changed; the
                                  screenshot's charts are not blank (traces in every chart box);
                                  at the run's end the page says the view stopped, and no error
  fault OUT BLACKBOX DBC NAME MS  the status panel showed the first fault NAME within MS ms of the
                                  controller sending the first CTRL_STATUS that names it (the black
                                  box's wall-clock stamp against the page's Date.now())
  log   OUT LOG DBC [UPLOADED]    scrubbing a served log: its first, middle and last samples shown,
                                  each equal to canmatrix's decode of that cycle's frame; a log the
                                  page uploaded (UPLOADED) shown in its place, to its last sample
  vendor-log DBC LOG              writes a candump -L log of random frames of every message of a
                                  DBC (multiplexors set to a page the DBC defines), with one frame
                                  of each kind the view refuses in the middle
  vendor OUT LOG DBC              a view served with that DBC (not our frame map): no charts, the
                                  notice in their place; the signals table holds each message's
                                  last frame, signal for signal as canmatrix decodes it (value,
                                  unit, label), with its frame count; the refused frames counted
Exit status 0 when every check passes, 1 otherwise.
"""
import json
import math
import os
import random
import re
import sys

import canmatrix.formats

sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "support"))
from verdict import check, finish  # noqa: E402
import matplotlib.image

# The page's columns (tools/view/view_state.hpp kSampleColumns) and the DBC signal of each.
SIGNAL_OF = {"cycle": "Cycle", "eps_n_m": "EpsN", "eps_t_m": "EpsT", "eps_phi_rad": "EpsPhi", "b_n_m": "BoundN",
             "b_t_m": "BoundT", "b_phi_rad": "BoundPhi", "d1_hat_rad_s2": "DHat1", "d2_hat_rad_s2": "DHat2",
             "d3_hat_rad_s2": "DHat3", "spool1": "Spool1", "spool2": "Spool2", "spool3": "Spool3",
             "tip_x_m": "TipX", "tip_y_m": "TipY", "ref_x_m": "RefX", "ref_y_m": "RefY", "mode": "Mode",
             "controlled": "Controlled", "flags": "Flags"}
ANY_LINE = re.compile(r"^\((\d+)\.(\d{6})\) (\S+) ([0-9A-F]{3}|[0-9A-F]{8})#(#[0-9A-F])?([0-9A-F]*)$")
LINE = re.compile(r"^\((\d+)\.(\d{6})\) (\S+) ([0-9A-F]{3}|[0-9A-F]{8})##([0-9A-F])([0-9A-F]*)$")
TRACES = [(0x1f, 0x5f, 0xbf), (0x22, 0xaa, 0x22), (0xdd, 0x88, 0x00)]  # view.js: blue, green, orange



def decoded(log, dbc, name):
    """{cycle: (t, {signal: value})} of every FD frame of message `name` in the log, via canmatrix."""
    db = canmatrix.formats.loadp_flat(dbc)
    frame = next(f for f in db.frames if f.name == name)
    out = {}
    for line in open(log):
        m = LINE.match(line.strip())
        if not m or int(m.group(4), 16) != frame.arbitration_id.id:
            continue
        values = {k: float(v.phys_value) for k, v in frame.decode(bytes.fromhex(m.group(6))).items()}
        out[int(values["Cycle"])] = (int(m.group(1)) + int(m.group(2)) * 1e-6, values)
    return out


def same_as_bus(shown, bus, what):
    """A displayed sample (column -> value) against the frame of its cycle."""
    cycle = shown["cycle"]
    if cycle not in bus:
        return check(False, f"{what}: cycle {cycle} has a CTRL_TELEMETRY frame in the black box")
    _, values = bus[cycle]
    bad = [f"{col} {shown[col]!r} vs {values[sig]!r}" for col, sig in SIGNAL_OF.items()
           if abs(float(shown[col]) - values[sig]) > 1e-9 + 1e-12 * abs(values[sig])]
    bad += [] if abs(shown["t_s"] - cycle * 1e-3) < 1e-9 else [f"t_s {shown['t_s']} for cycle {cycle}"]
    return check(not bad, f"{what}: cycle {cycle}, {len(SIGNAL_OF)} values equal canmatrix's decode of the bus frame"
                 + (f" (not: {bad[:3]})" if bad else ""))


def traces_in(img, box, colors):
    """Pixels of the box (CSS px = screenshot px) within 40 of any trace colour."""
    x, y, w, h = (int(round(v)) for v in box)
    part = img[max(0, y):y + h, max(0, x):x + w, :3]
    scale = 255.0 if part.max() <= 1.0 else 1.0
    part = part * scale
    n = 0
    for c in colors:
        n += int((abs(part - c).max(axis=2) < 40).sum())
    return n


def live(out, blackbox, dbc):
    r = json.load(open(f"{out}/live.json"))
    check(not r["errors"], f"the page loaded and ran without errors ({r['errors'][:2]})")
    check(r.get("http_status") == 200, f"HTTP {r.get('http_status')} for the page")
    bus = decoded(blackbox, dbc, "CTRL_TELEMETRY")
    check(len(bus) > 100, f"the black box holds {len(bus)} CTRL_TELEMETRY frames")
    shown = [s["last"] for s in r["shown"] if s["last"]]
    cycles = sorted({s["cycle"] for s in shown})
    check(len(cycles) >= 5, f"the displayed values changed while the bench ran: {len(cycles)} different samples shown "
                            f"in 3 s (cycles {cycles[0]}..{cycles[-1]}), first data {r['first_data_ms']} ms after loading")
    check(all(str(s["last"]["cycle"]) == s["text"] for s in r["shown"] if s["last"]),
          "the panel's 'last sample' cycle is the sample the charts end on")
    for s in {x["cycle"]: x for x in shown}.values():
        same_as_bus(s, bus, "displayed")
    img = matplotlib.image.imread(f"{out}/screenshot.png")
    for box_id, box in r["boxes"].items():
        colors = TRACES if box_id in ("chart-spool", "chart-dhat") else TRACES[:1]
        n = traces_in(img, box, colors)
        check(n >= 150, f"screenshot: {box_id} shows its traces ({n} trace pixels)")
    check("the view has stopped" in r.get("end_text", ""),
          f"at the run's end the page says the view stopped, without errors: {r.get('end_text')!r}")
    # The signals table at the end: the last CTRL_TELEMETRY the view took, as canmatrix decodes it.
    tel = next((e for e in r.get("signals") or [] if e["message"] == "CTRL_TELEMETRY"), None)
    if check(tel is not None, "the signals table holds CTRL_TELEMETRY at the run's end"):
        db = canmatrix.formats.loadp_flat(dbc)
        frame = db.frame_by_name("CTRL_TELEMETRY")
        cycle = int(dict(tel["signals"])["Cycle"])
        raw = next((d for ident, _, _, d in log_frames(blackbox) if ident == frame.arbitration_id.id and
                    int(frame.decode(d)["Cycle"].raw_value) == cycle), None)
        if check(raw is not None, f"its cycle {cycle} is a frame of the black box"):
            table_equals_frame(tel, frame, raw, f"CTRL_TELEMETRY of cycle {cycle} in the table")


def fault(out, blackbox, dbc, name, limit_ms):
    r = json.load(open(f"{out}/fault.json"))
    check(not r["errors"], f"the page ran without errors ({r['errors'][:2]})")
    status = decoded(blackbox, dbc, "CTRL_STATUS")
    first = min((c for c, (t, v) in status.items() if v["FirstFault"] != 0), default=None)
    if not check(first is not None, "the controller reported a first fault on the bus"):
        return
    t_bus, v = status[first]
    latency = r["fault_shown_at_ms"] - t_bus * 1e3
    check(r["fault_name"] == name and r["panel"] == name, f"the panel names the fault: {r['panel']!r} (want {name!r})")
    check(r["fault_cycle"] == int(v["FaultCycle"]), f"fault cycle {r['fault_cycle']} (the bus: {int(v['FaultCycle'])})")
    check(0 <= latency <= limit_ms, f"shown {latency:.1f} ms after the controller sent it (at most {limit_ms} ms)")
    print(f"NUMBERS: fault {name} on the bus at cycle {first}, in the status panel {latency:.1f} ms later")


def log(out, logfile, dbc, uploaded=None):
    r = json.load(open(f"{out}/log.json"))
    check(not r["errors"], f"the page ran without errors ({r['errors'][:2]})")
    bus = decoded(logfile, dbc, "CTRL_TELEMETRY")
    cycles = sorted(bus)
    check(r["scrub_max"] == len(cycles) - 1, f"the slider spans the log's {len(cycles)} samples")
    check(r["at_start"]["cycle"] == cycles[0] and r["at_end"]["cycle"] == cycles[-1],
          f"scrubbed to the start (cycle {r['at_start']['cycle']}) and the end (cycle {r['at_end']['cycle']})")
    check(r["at_middle"]["cycle"] == cycles[(len(cycles) - 1) // 2], f"and the middle (cycle {r['at_middle']['cycle']})")
    for k in ("at_start", "at_middle", "at_end"):
        same_as_bus(r[k], bus, f"scrubbed {k[3:]}")
    if uploaded:
        u = r.get("uploaded")
        if not check(u is not None, "the page opened the uploaded log"):
            return
        up = decoded(uploaded, dbc, "CTRL_TELEMETRY")
        check(u["scrub_max"] == len(up) - 1 and str(len(up)) + " samples" in u["source_text"],
              f"the uploaded log in the page: {u['source_text']!r}, the slider over its {len(up)} samples")
        same_as_bus(u["at_end"], up, "the uploaded log's end")


def shown_value_matches(sig, text, value, raw):
    """The table's text ("12.5 degC \"hot\"") against canmatrix's physical value and raw value."""
    if text.startswith("0x"):  # an E2E CRC, in hex
        return None if int(text, 16) == int(raw) else f"{text} vs raw {int(raw):#x}"
    label = None
    if text.endswith('"'):
        text, label = text[:-1].rsplit(' "', 1)
    number, _, unit = text.partition(" ")
    if unit != (sig.unit or ""):
        return f"unit {unit!r}, DBC {sig.unit!r}"
    want_label = sig.values.get(int(raw)) if not sig.is_float and sig.values else None
    if label != want_label:
        return f"label {label!r}, canmatrix {want_label!r}"
    v, want = float(number), float(value)
    if math.isnan(want) or math.isnan(v):
        return None if math.isnan(want) and math.isnan(v) else f"{number} vs {want!r}"
    tol = 1e-12 * abs(want) if sig.is_float else abs(float(sig.factor)) / 2 + 1e-9 * abs(want)
    return None if abs(v - want) <= tol else f"{number} vs {want!r}"


def table_equals_frame(entry, frame, data, what):
    """One message of the signals table against canmatrix's decode of a frame's payload."""
    theirs = frame.decode(data)
    mine = dict(entry["signals"])
    bad = [] if sorted(mine) == sorted(theirs) else [f"signals {sorted(mine)} vs canmatrix {sorted(theirs)}"]
    for name, d in theirs.items():
        if name in mine:
            err = shown_value_matches(frame.signal_by_name(name), mine[name], d.phys_value, d.raw_value)
            bad += [f"{name}: {err}"] if err else []
    return check(not bad, f"{what}: {len(mine)} signals as canmatrix decodes them" + (f" (not: {bad[:3]})" if bad else ""))


def log_frames(path):
    """(id, extended, fd, payload) of each frame line of a candump -L log."""
    for line in open(path):
        m = ANY_LINE.match(line.strip())
        if m:
            yield int(m.group(4), 16), len(m.group(4)) == 8, m.group(5) is not None, bytes.fromhex(m.group(6))


def set_intel_bits(data, start, length, value):
    n = int.from_bytes(data, "little")
    mask = ((1 << length) - 1) << start
    return ((n & ~mask) | (value << start & mask)).to_bytes(len(data), "little")


def vendor_log(dbc, path, per_message=50, seed=7):
    rng = random.Random(seed)
    db = canmatrix.formats.loadp_flat(dbc)
    lines, t = [], 1000.0
    for k in range(per_message):
        for f in db.frames:
            data = bytes(rng.getrandbits(8) for _ in range(f.size))
            for s in f.signals:
                if s.is_multiplexer:
                    assert s.is_little_endian, "vendor_log sets Intel multiplexors only"
                    pages = sorted({x.multiplex for x in f.signals if isinstance(x.multiplex, int)})
                    page = pages[-1] if k == per_message - 1 else rng.choice(pages)  # the table ends on the last
                    data = set_intel_bits(data, s.start_bit, s.size, page)
            ident = f"{f.arbitration_id.id:08X}" if f.arbitration_id.extended else f"{f.arbitration_id.id:03X}"
            lines.append(f"({t:.6f}) vcan0 {ident}#{data.hex().upper()}")
            t += 0.001
        if k == per_message // 2:  # the refused: a short frame, an unknown id, FD for a classic message
            e = next(f for f in db.frames if f.arbitration_id.extended)
            lines += [f"({t:.6f}) vcan0 {db.frames[0].arbitration_id.id:03X}#0102",
                      f"({t:.6f}) vcan0 7FF#00",
                      f"({t:.6f}) vcan0 {e.arbitration_id.id:08X}##0{'00' * e.size}"]
    open(path, "w").write("\n".join(lines) + "\n")
    print(f"wrote {len(lines)} frames of {len(db.frames)} messages to {path}")


def vendor(out, logfile, dbc):
    r = json.load(open(f"{out}/signals.json"))
    check(not r["errors"], f"the page ran without errors ({r['errors'][:2]})")
    h = r["hidden"]
    check(h["charts"] and h["controller-panel"] and h["scrub"] and not h["charts-off"],
          f"no charts, no controller panel, no slider; the notice shown ({h})")
    check("not the controller's frame map" in r["notice"], f"the notice says why: {r['notice'][:120]!r}")
    db = canmatrix.formats.loadp_flat(dbc)
    last, count = {}, {}
    for ident, ext, fd, data in log_frames(logfile):
        f = db.frame_by_id(canmatrix.ArbitrationId(ident, extended=ext))
        if f is None or fd or len(data) != f.size:
            continue
        last[f.name], count[f.name] = data, count.get(f.name, 0) + 1
    shown = {e["message"]: e for e in r["signals"]}
    check(sorted(shown) == sorted(last), f"the table holds every message of the log: {sorted(shown)}")
    for name, e in shown.items():
        if name in last:
            check(e["frames"] == count[name], f"{name}: {e['frames']} frames counted (the log: {count[name]})")
            table_equals_frame(e, db.frame_by_name(name), last[name], f"{name}, its last frame")
    refused = dict(r["refused"])
    want = {"unknown_id": "1", "wrong_format": "1", "wrong_length": "1"}
    check(all(refused.get(k) == v for k, v in want.items()) and
          all(v == "0" for k, v in refused.items() if k not in want), f"refused by the view: {refused}")
    rows = len(r["table_rows"])
    check(rows == len(shown) + sum(len(e["signals"]) for e in shown.values()), f"the page's table has {rows} rows")


def main():
    what = sys.argv[1] if len(sys.argv) > 1 else ""
    if what == "live" and len(sys.argv) == 5:
        live(*sys.argv[2:])
    elif what == "fault" and len(sys.argv) == 7:
        fault(*sys.argv[2:6], float(sys.argv[6]))
    elif what == "log" and len(sys.argv) in (5, 6):
        log(*sys.argv[2:])
    elif what == "vendor-log" and len(sys.argv) == 4:
        vendor_log(*sys.argv[2:])
        return 0
    elif what == "vendor" and len(sys.argv) == 5:
        vendor(*sys.argv[2:])
    else:
        print(__doc__)
        return 2
    return finish()


if __name__ == "__main__":
    sys.exit(main())
