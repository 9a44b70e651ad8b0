#!/usr/bin/python3
"""Our pcap (LINKTYPE_CAN_SOCKETCAN) decoded by tshark (Debian tshark; 4.0 here).

canlog_sample write puts the same frames in a candump log and a pcap; tshark must decode every
packet of the pcap as the frame our reader reads from the log: count, time (us), CAN vs CAN FD,
id, extended / remote / error flags, length, BRS / ESI, data; for error frames the class bits
(can.err.* booleans and reserved) and the data bytes the dissector shows (lost-arbitration bit,
controller status, protocol type and location, transceiver, controller-specific bytes 5-7).

Wireshark's CAN heuristics (AUTOSAR NM, ...) are disabled: they would take some payloads away
from the data dissector (id 0 looked like AUTOSAR NM). Wireshark 4.0 quirk: a remote frame's
payload is shown as data (can.len bytes of zeros, what the pcap holds), not as "no data".

Usage: check_tshark.py --sample CANLOG_SAMPLE
"""
import argparse
import json
import sys

sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, __import__("os").path.dirname(__file__))
from interop_common import Check, cleanup, dump, main_wrapper, require_tool, run, us, workdir  # noqa: E402

HEURISTICS = ["autosar_nm_can_heur", "ipdu_multiplexer_can_heur", "obd-ii_can_heur", "signal_pdu_can_heur"]
CLASS_BITS = ["tx_timeout", "lostarb", "ctrl", "prot", "trx", "ack", "busoff", "buserror", "restarted"]
CTRL_BITS = ["rx_overflow", "tx_overflow", "rx_warning", "tx_warning", "rx_passive", "tx_passive", "active"]
PROT_BITS = ["bit", "form", "stuff", "bit0", "bit1", "overload", "active", "tx"]
FIELDS = (["frame.time_epoch", "_ws.col.Protocol", "can.id", "can.flags.xtd", "can.flags.rtr", "can.flags.err", "can.len",
           "canfd.flags.brs", "canfd.flags.esi", "data.data", "can.err.reserved", "can.err.lostarb.bitnum",
           "can.err.prot.location", "can.err.trx.canh", "can.err.trx.canl", "can.err.ctrl_specific"]
          + [f"can.err.{b}" for b in CLASS_BITS] + [f"can.err.ctrl.{b}" for b in CTRL_BITS]
          + [f"can.err.prot.type.{b}" for b in PROT_BITS])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sample", required=True)
    args = ap.parse_args()
    tshark = require_tool("tshark", "tshark")

    tmp = workdir("tshark")
    chk = Check("tshark")
    log, pcap = f"{tmp}/ours.log", f"{tmp}/ours.pcap"
    run([args.sample, "write", log, pcap])
    ours = dump(args.sample, log)
    cmd = [tshark, "-r", pcap, "-T", "json"]
    for h in HEURISTICS:
        cmd += ["--disable-heuristic", h]
    for f in FIELDS:
        cmd += ["-e", f]
    packets = [p["_source"]["layers"] for p in json.loads(run(cmd))]
    chk.same("packets", len(ours), len(packets), "tshark")

    def one(p, field, default=None):
        v = p.get(field)
        return v[0] if v else default

    counts = {"classic": 0, "remote": 0, "fd": 0, "error": 0}
    for k, (o, p) in enumerate(zip(ours, packets)):
        w = f"packet {k + 1} (id {o['id']:#x})"
        chk.same(f"{w} time_us", o["timestamp_us"], us(one(p, "frame.time_epoch", "0")), "tshark")
        chk.same(f"{w} protocol", "CANFD" if o["fd"] else "CAN", one(p, "_ws.col.Protocol"), "tshark")
        chk.same(f"{w} length", o["len"], int(one(p, "can.len", "-1")), "tshark")
        data = bytes.fromhex(o["data"])
        if o["error"]:
            counts["error"] += 1
            chk.same(f"{w} error flag", "1", one(p, "can.flags.err"), "tshark")
            cls = sum(1 << i for i, b in enumerate(CLASS_BITS) if one(p, f"can.err.{b}") == "1")
            cls |= int(one(p, "can.err.reserved", "0"), 16) << 9
            chk.same(f"{w} error class", o["id"], cls, "tshark")
            if o["id"] & 0x2:
                chk.same(f"{w} lost arbitration bit (data[0])", data[0], int(one(p, "can.err.lostarb.bitnum", "-1")), "tshark")
            if o["id"] & 0x4:
                ctrl = sum(1 << i for i, b in enumerate(CTRL_BITS) if one(p, f"can.err.ctrl.{b}") == "1")
                chk.same(f"{w} controller status (data[1] & 0x7F)", data[1] & 0x7F, ctrl, "tshark")
            if o["id"] & 0x8:
                prot = sum(1 << i for i, b in enumerate(PROT_BITS) if one(p, f"can.err.prot.type.{b}") == "1")
                chk.same(f"{w} protocol type (data[2])", data[2], prot, "tshark")
                chk.same(f"{w} protocol location (data[3])", data[3], int(one(p, "can.err.prot.location", "-1")), "tshark")
            if o["id"] & 0x10:
                chk.same(f"{w} transceiver (data[4])", data[4],
                         int(one(p, "can.err.trx.canh", "0")) | int(one(p, "can.err.trx.canl", "0")) << 4, "tshark")
            chk.same(f"{w} controller specific (data[5:8])", data[5:8].hex(" "), one(p, "can.err.ctrl_specific"), "tshark")
        else:
            chk.same(f"{w} id", o["id"], int(one(p, "can.id", "-1")), "tshark")
            chk.same(f"{w} extended", o["extended"], one(p, "can.flags.xtd") == "1", "tshark")
            chk.same(f"{w} error flag", one(p, "can.flags.err", "0"), "0", "tshark")
            if o["fd"]:
                counts["fd"] += 1
                chk.same(f"{w} brs", o["brs"], one(p, "canfd.flags.brs") == "1", "tshark")
                chk.same(f"{w} esi", o["esi"], one(p, "canfd.flags.esi") == "1", "tshark")
            else:
                counts["remote" if o["rtr"] else "classic"] += 1
                chk.same(f"{w} remote", o["rtr"], one(p, "can.flags.rtr") == "1", "tshark")
                chk.same(f"{w} no FD flags", None, one(p, "canfd.flags.brs"), "tshark")
            # Wireshark 4.0 shows a remote frame's (zero) payload as data.
            want = bytes(o["len"]) if o["rtr"] else data
            chk.same(f"{w} data", want.hex(), one(p, "data.data", ""), "tshark")
        chk.compared += 1

    print(f"tshark: {len(ours)} frames in the pcap, {len(packets)} decoded: {counts}")
    code = chk.finish(f"{chk.compared} packets compared")
    cleanup(tmp, code == 0)
    return code


if __name__ == "__main__":
    main_wrapper(main)
