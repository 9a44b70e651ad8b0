#!/usr/bin/python3
"""The canopen_cia406 exchange as two outside tools read it.

test_cia406 (its TheExchangeDecodesWithTheShippedDbc test) writes the bring-up of one encoder and
20 operational periods as a candump -L log. Then:
  canmatrix (python3-canmatrix) decodes every frame with config/devices/cia406_encoders.dbc: each
  is a message of it, of its length; NMT resets then starts node 0x21; the SDO downloads are
  CiA 406's scaling and CiA 301's PDO mapping procedure in order, each answered "download done";
  the heartbeat goes boot-up -> operational; the 20 positions are the count the test set.
  tshark (Wireshark's CANopen dissector, on a pcap of the same frames) agrees frame by frame:
  function code and node id, NMT command, SDO index, sub-index and data, heartbeat state, SYNC
  counter, PDO bytes.
usage: check_cia406_log.py <test_cia406 binary> <dbc>
"""
import os
import re
import struct
import subprocess
import sys
import tempfile

import canmatrix.formats

sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "support"))
from verdict import check, finish  # noqa: E402

LINE = re.compile(r"^\((\d+)\.(\d{6})\) \S+ ([0-9A-F]{3})#([0-9A-F]*)$")
NODE = 0x21
COUNTS = 65536 + 1234
# The start-up an ECU owes a CiA 406 encoder (docs/devices.md), stated here on its own.
DOWNLOADS = [(0x6000, 0, 0x0004), (0x6001, 0, 131072), (0x6002, 0, 131072), (0x1800, 1, 0x80000000 | 0x1A1),
             (0x1A00, 0, 0), (0x1A00, 1, 0x60040020), (0x1A00, 0, 1), (0x1800, 2, 1), (0x1800, 1, 0x1A1),
             (0x1007, 0, 500), (0x1017, 0, 10)]


def main():
    if len(sys.argv) != 3:
        print(__doc__)
        return 2
    binary, dbc = sys.argv[1:]
    tmp = tempfile.mkdtemp()
    log, pcap = f"{tmp}/cia406.log", f"{tmp}/cia406.pcap"
    env = dict(os.environ, EXC_CIA406_LOG=log)
    subprocess.run([binary, "--gtest_filter=Cia406.TheExchangeDecodesWithTheShippedDbc"], env=env, check=True,
                   stdout=subprocess.DEVNULL)
    frames = []
    for line in open(log):
        m = LINE.match(line.strip())
        if not m:
            check(False, f"a classic frame line: {line.strip()}")
            continue
        frames.append((int(m.group(1)), int(m.group(2)), int(m.group(3), 16), bytes.fromhex(m.group(4))))
    check(len(frames) > 100, f"{len(frames)} frames in the log")

    db = canmatrix.formats.loadp_flat(dbc)
    named = []
    for _, _, ident, data in frames:
        f = db.frame_by_id(canmatrix.ArbitrationId(ident))
        if f is None or f.size != len(data):
            check(False, f"0x{ident:03X} [{len(data)}] is a message of the DBC, of its length")
            continue
        named.append((f.name, {k: v for k, v in f.decode(data).items()}))

    nmt = [(str(d["Command"].named_value), int(d["NodeId"].raw_value)) for n, d in named if n == "NMT"]
    check(nmt == [("reset_communication", NODE), ("start", NODE)], f"NMT: {nmt}")
    downloads = [(int(d["Index"].raw_value), int(d["SubIndex"].raw_value), int(d["Data"].raw_value))
                 for n, d in named if n == "ENC_BOOM_SDO_RX"]
    check(downloads == DOWNLOADS, f"the {len(downloads)} SDO downloads are the start-up in order")
    answers = [str(d["Command"].named_value) for n, d in named if n == "ENC_BOOM_SDO_TX"]
    check(answers == ["download_done"] * len(DOWNLOADS), f"each answered: {sorted(set(answers))}")
    states = [str(d["NmtState"].named_value) for n, d in named if n == "ENC_BOOM_HEARTBEAT"]
    check(states[:2] == ["boot_up", "operational"] and set(states[1:]) == {"operational"},
          f"heartbeats: {states[:3]}... ({len(states)})")
    pos = [float(d["Position"].phys_value) for n, d in named if n == "ENC_BOOM_TPDO1"]
    want = COUNTS * 2 * 3.141592653589793 / 131072 - 3.141592653589793
    check(len(pos) >= 20 and all(abs(p - want) < 1e-9 for p in pos[-20:]), f"the last 20 positions are {want:.9f} rad")

    # The same frames as a pcap (LINKTYPE_CAN_SOCKETCAN) for tshark's CANopen dissector.
    with open(pcap, "wb") as out:
        out.write(struct.pack("<IHHiIII", 0xA1B2C3D4, 2, 4, 0, 0, 65535, 227))
        for s, us, ident, data in frames:
            pkt = struct.pack(">IBBBB", ident, len(data), 0, 0, 0) + data.ljust(8, b"\0")
            out.write(struct.pack("<IIII", s, us, len(pkt), len(pkt)) + pkt)
    fields = ["can.id", "canopen.function_code", "canopen.node_id", "canopen.nmt_ctrl.cd", "canopen.nmt_ctrl.node_id",
              "canopen.sdo.main_idx", "canopen.sdo.sub_idx", "canopen.sdo.data.bytes", "canopen.nmt_guard.state",
              "canopen.sync.counter", "canopen.pdo.data.bytes"]
    cmd = ["tshark", "-r", pcap, "-d", "can.subdissector,canopen", "-T", "fields", "-E", "separator=|"]
    for f in fields:
        cmd += ["-e", f]
    rows = [r.split("|") for r in subprocess.run(cmd, capture_output=True, text=True, check=True).stdout.splitlines()]
    check(len(rows) == len(frames), f"tshark read {len(rows)} packets")
    bad = []
    for (_, _, ident, data), r in zip(frames, rows):
        v = dict(zip(fields, r))
        func, node = ident >> 7, ident & 0x7F
        if int(v["can.id"]) != ident or int(v["canopen.function_code"], 16) != func:
            bad.append(f"0x{ident:03X}: id/function {v['can.id']} {v['canopen.function_code']}")
            continue
        if ident == 0:
            ok = int(v["canopen.nmt_ctrl.cd"], 16) == data[0] and int(v["canopen.nmt_ctrl.node_id"], 16) == data[1]
        elif ident == 0x80:
            ok = int(v["canopen.sync.counter"]) == data[0]
        elif func in (0xB, 0xC):  # SDO answer, request
            ok = (int(v["canopen.node_id"], 16) == node and int(v["canopen.sdo.main_idx"], 16) == data[1] | data[2] << 8
                  and int(v["canopen.sdo.sub_idx"], 16) == data[3]
                  and (func == 0xB or bytes.fromhex(v["canopen.sdo.data.bytes"]) == data[4:8]))
        elif func == 0xE:
            ok = int(v["canopen.node_id"], 16) == node and int(v["canopen.nmt_guard.state"], 16) == data[0]
        elif func == 0x3:
            ok = int(v["canopen.node_id"], 16) == node and bytes.fromhex(v["canopen.pdo.data.bytes"]) == data
        else:
            ok = False
        if not ok:
            bad.append(f"0x{ident:03X} {data.hex()}: tshark {r}")
    check(not bad, f"tshark's CANopen dissector reads every frame as sent ({len(bad)} differ{': ' + bad[0] if bad else ''})")
    return finish()


if __name__ == "__main__":
    sys.exit(main())
