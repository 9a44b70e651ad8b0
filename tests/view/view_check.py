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
Exit status 0 when every check passes, 1 otherwise.
"""
import json
import re
import sys

import canmatrix.formats
import matplotlib.image

# The page's columns (tools/view/view_state.hpp kSampleColumns) and the DBC signal of each.
SIGNAL_OF = {"cycle": "Cycle", "eps_n_m": "EpsN", "eps_t_m": "EpsT", "eps_phi_rad": "EpsPhi", "b_n_m": "BoundN",
             "b_t_m": "BoundT", "b_phi_rad": "BoundPhi", "d1_hat_rad_s2": "DHat1", "d2_hat_rad_s2": "DHat2",
             "d3_hat_rad_s2": "DHat3", "spool1": "Spool1", "spool2": "Spool2", "spool3": "Spool3",
             "tip_x_m": "TipX", "tip_y_m": "TipY", "ref_x_m": "RefX", "ref_y_m": "RefY", "mode": "Mode",
             "controlled": "Controlled", "flags": "Flags"}
LINE = re.compile(r"^\((\d+)\.(\d{6})\) (\S+) ([0-9A-F]{3}|[0-9A-F]{8})##([0-9A-F])([0-9A-F]*)$")
TRACES = [(0x1f, 0x5f, 0xbf), (0x22, 0xaa, 0x22), (0xdd, 0x88, 0x00)]  # view.js: blue, green, orange

failed = 0


def check(ok, what):
    global failed
    print(("ok: " if ok else "FAIL: ") + what)
    failed += 0 if ok else 1
    return ok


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


def main():
    what = sys.argv[1] if len(sys.argv) > 1 else ""
    if what == "live" and len(sys.argv) == 5:
        live(*sys.argv[2:])
    elif what == "fault" and len(sys.argv) == 7:
        fault(*sys.argv[2:6], float(sys.argv[6]))
    elif what == "log" and len(sys.argv) in (5, 6):
        log(*sys.argv[2:])
    else:
        print(__doc__)
        return 2
    print(f"{'FAIL' if failed else 'PASS'}: {failed} check(s) failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
