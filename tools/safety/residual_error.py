#!/usr/bin/env python3
"""Residual error rate of the frame map's E2E CRCs on a binary symmetric channel (IEC 61784-3
black channel): per message of config/excavator.dbc, for the CRC it uses now (its E2E_Profile
attribute: P01 CRC-8 0x1D, P05 CRC-16 0x1021) and for the old scheme (CRC-8 0x1D in byte 0 on
every frame).

An error pattern e over the n = 8 * len transmitted bits goes undetected when its syndrome is 0.
The CRC is affine over GF(2), so the syndrome is linear in e: the undetected patterns are the
codewords of the binary linear code C = ker(H), where column i of H (r rows) is the syndrome of
bit i alone. C's dual is the row space of H: its 2^r words are enumerated here, and the
MacWilliams identity gives C's weight distribution A_w exactly (Krawtchouk sums, integers), the
Hamming distance (least w >= 1 with A_w > 0), and the residual error probability

    R(p) = sum_{w>=1} A_w p^w (1-p)^(n-w) = 2^-r sum_j B_j (1-2p)^j - (1-p)^n,

B_j the dual's weight distribution (computed with exact fractions). Lambda = R(p) * frames per
hour (GenMsgCycleTime; an event message at its minimum gap, GenMsgDelayTime, as if sent back to
back), per message and summed. Only the standard library is used.

    python3 tools/safety/residual_error.py [--dbc config/excavator.dbc] [--p 1e-2] [--check]

--check: exit 1 unless every CAN FD message's CRC has a Hamming distance of at least 4 now.
"""
import argparse
import fractions
import math
import os
import re
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT_DBC = os.path.join(HERE, "..", "..", "config", "excavator.dbc")
SIL3_LAMBDA_PER_H = 1e-9  # IEC 61784-3: the communication's share of SIL 3 (1 % of 1e-7 /h)


def crc_register(width, poly, data, init=0):
    """MSB-first CRC register after `data`, no reflection, no final XOR."""
    top, mask, crc = 1 << (width - 1), (1 << width) - 1, init
    for byte in data:
        crc ^= byte << (width - 8)
        for _ in range(8):
            crc = ((crc << 1) ^ poly) & mask if crc & top else (crc << 1) & mask
    return crc


# Each scheme gives the syndrome (r bits) of an error pattern over the frame's bytes: the CRC's
# linear part over the protected bytes (the data ID's bytes are fixed, so they are zero in the
# error, but a data ID appended after the payload still clocks the register) XOR the error in the
# CRC field. Init values and final XORs are affine constants: they cancel.
def syndrome_p01(err):  # AUTOSAR P01 / old scheme: CRC-8 0x1D over [id lo, id hi, bytes 1..n-1], CRC in byte 0
    return crc_register(8, 0x1D, err[1:]) ^ err[0]


def syndrome_p05(err):  # AUTOSAR P05, offset 0: CRC-16 0x1021 over [bytes 2..n-1, id lo, id hi], bytes 0..1 LE
    return crc_register(16, 0x1021, bytes(err[2:]) + b"\0\0") ^ (err[0] | err[1] << 8)


SCHEMES = {"P01": (8, syndrome_p01), "P05": (16, syndrome_p05), "old": (8, syndrome_p01)}
SCHEME_TEXT = {"P01": "P01 CRC-8 0x1D", "P05": "P05 CRC-16 0x1021", "old": "old CRC-8 0x1D"}


class Code:
    """The undetected-error code of one scheme on one frame length."""

    def __init__(self, scheme, length):
        self.r, syn = SCHEMES[scheme]
        self.n = 8 * length
        cols = []
        for i in range(self.n):
            e = bytearray(length)
            e[i // 8] = 1 << (i % 8)
            cols.append(syn(e))
        self.columns = cols
        # Rows of H as n-bit integers (bit i = bit k of column i); the dual code's generators.
        rows = [sum(((c >> k) & 1) << i for i, c in enumerate(cols)) for k in range(self.r)]
        # Dual weight distribution: every combination of the rows, in Gray-code order.
        b = [0] * (self.n + 1)
        word = 0
        b[0] = 1
        for g in range(1, 1 << self.r):
            word ^= rows[(g & -g).bit_length() - 1]
            b[word.bit_count()] += 1
        self.rank = self._rank(rows)
        self.b = b

    @staticmethod
    def _rank(rows):
        basis, rank = [], 0
        for v in rows:
            for x in basis:
                v = min(v, v ^ x)
            if v:
                basis.append(v)
                rank += 1
        return rank

    def a(self, w):
        """Number of undetected error patterns of weight w (MacWilliams, exact)."""
        n, total = self.n, 0
        for j, bj in enumerate(self.b):
            if bj == 0:
                continue
            k_w = sum((-1) ** k * math.comb(j, k) * math.comb(n - j, w - k) for k in range(0, min(j, w) + 1))
            total += bj * k_w
        # The enumeration counts each dual word 2^(r - rank) times; the ratio is the same.
        count = sum(self.b)
        assert total % count == 0
        return total // count

    def hamming_distance(self, limit=16):
        for w in range(1, limit + 1):
            if self.a(w):
                return w, self.a(w)
        return None, 0

    def residual(self, p):
        """R(p), exact for a rational p."""
        p = fractions.Fraction(p)
        q = 1 - 2 * p
        s = sum(bj * q**j for j, bj in enumerate(self.b) if bj)
        return s / sum(self.b) - (1 - p) ** self.n


def parse_dbc(path):
    """Messages (id, name, size, fd, cycle ms, profile) from BO_ lines and BA_ attributes."""
    text = open(path, encoding="utf-8").read()
    msgs = {}
    for m in re.finditer(r"^BO_\s+(\d+)\s+(\w+)\s*:\s*(\d+)\s+\w+", text, re.M):
        mid = int(m.group(1))
        msgs[mid] = {"id": mid, "name": m.group(2), "size": int(m.group(3)), "fd": False, "cycle_ms": 0.0, "profile": None}
    enums = {}
    for m in re.finditer(r'^BA_DEF_\s+BO_\s+"(\w+)"\s+ENUM\s+([^;]*);', text, re.M):
        enums[m.group(1)] = [s.strip().strip('"') for s in m.group(2).split(",")]
    defaults = {}
    for m in re.finditer(r'^BA_DEF_DEF_\s+"(\w+)"\s+("?[^";]*"?)\s*;', text, re.M):
        defaults[m.group(1)] = m.group(2).strip('"')
    for msg in msgs.values():
        msg["profile"] = defaults.get("E2E_Profile", "None")
        msg["cycle_ms"] = float(defaults.get("GenMsgCycleTime", 0))
    for m in re.finditer(r'^BA_\s+"(\w+)"\s+BO_\s+(\d+)\s+("?[^";]*"?)\s*;', text, re.M):
        attr, mid, val = m.group(1), int(m.group(2)), m.group(3).strip('"')
        if mid not in msgs:
            continue
        if attr in enums and val.isdigit():
            val = enums[attr][int(val)]
        if attr == "GenMsgCycleTime":
            msgs[mid]["cycle_ms"] = float(val)
        elif attr == "GenMsgSendType":
            msgs[mid]["event"] = val == "Event"
        elif attr == "GenMsgDelayTime":
            msgs[mid]["min_gap_ms"] = float(val)
        elif attr == "VFrameFormat":
            msgs[mid]["fd"] = val.endswith("_FD")
        elif attr == "E2E_Profile":
            msgs[mid]["profile"] = val
    return list(msgs.values())


def sci(x):
    return "0" if x == 0 else f"{x:.2e}"


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dbc", default=DEFAULT_DBC)
    ap.add_argument("--p", type=str, default="1e-2", help="bit error probability (IEC 61784-3 default 1e-2)")
    ap.add_argument("--check", action="store_true", help="fail unless every CAN FD message's CRC has HD >= 4 now")
    args = ap.parse_args(argv)
    p = fractions.Fraction(args.p)
    msgs = parse_dbc(args.dbc)
    codes = {}

    def code(scheme, size):
        if (scheme, size) not in codes:
            codes[(scheme, size)] = Code(scheme, size)
        return codes[(scheme, size)]

    print(f"Residual error per IEC 61784-3 (binary symmetric channel, p = {float(p):g}), frame map {os.path.basename(args.dbc)}")
    print()
    print("| message | bytes | frames/h | CRC now | HD | A_HD | R(p) | Lambda /h | 2^-r Lambda /h "
          "| old CRC-8: HD | A_HD | R(p) | Lambda /h |")
    print("|---|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    total_now = total_old = total_bound = 0.0
    failures = []
    for m in msgs:
        if m["profile"] not in ("P01", "P05"):
            failures.append(f"{m['name']}: E2E_Profile {m['profile']} (not P01 or P05)")
            continue
        # An event message counts at its minimum gap (GenMsgDelayTime): as if sent back to back.
        every_ms = m.get("min_gap_ms", 0.0) if m.get("event") else m["cycle_ms"]
        per_h = 3600e3 / every_ms if every_ms > 0 else 0.0
        now, old = code(m["profile"], m["size"]), code("old", m["size"])
        hd_now, a_now = now.hamming_distance()
        hd_old, a_old = old.hamming_distance()
        r_now, r_old = float(now.residual(p)), float(old.residual(p))
        bound = 2.0 ** -now.r * per_h
        total_now += r_now * per_h
        total_old += r_old * per_h
        total_bound += bound
        print(f"| {m['name']} | {m['size']} | {per_h:.3g} | {SCHEME_TEXT[m['profile']]} | {hd_now} | {a_now} | "
              f"{sci(r_now)} | {sci(r_now * per_h)} | {sci(bound)} | {hd_old} | {a_old} | {sci(r_old)} | "
              f"{sci(r_old * per_h)} |")
        if m["fd"] and (hd_now is None or hd_now < 4):
            failures.append(f"{m['name']}: Hamming distance {hd_now} < 4 on a CAN FD frame")
    print(f"| **bus** | | | | | | | **{sci(total_now)}** | **{sci(total_bound)}** | | | | **{sci(total_old)}** |")
    print()
    verdict_now = "meets" if total_now < SIL3_LAMBDA_PER_H else "does not meet"
    verdict_old = "meets" if total_old < SIL3_LAMBDA_PER_H else "does not meet"
    print(f"SIL 3 communication share (IEC 61784-3): Lambda < {SIL3_LAMBDA_PER_H:g} /h. "
          f"Now: {sci(total_now)} /h ({verdict_now}); old: {sci(total_old)} /h ({verdict_old}).")
    if args.check:
        for f in failures:
            print("FAIL: " + f, file=sys.stderr)
        if failures:
            return 1
        print("check: every CAN FD message's CRC has Hamming distance >= 4")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
