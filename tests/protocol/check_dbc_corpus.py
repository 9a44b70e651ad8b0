#!/usr/bin/python3
"""Our DBC reader and generic signal access (dbc_probe) against canmatrix, on any DBC.

The corpus: FILES random DBC files with every feature the reader takes (Intel and Motorola
signals of 1..64 bits, signed and unsigned, IEEE float and double, simple multiplexing, extended
multiplexing with SG_MUL_VAL_ ranges, VAL_ and VAL_TABLE_, standard and extended ids, CAN FD
sizes, receivers), generated here as text, read by canmatrix and written back by canmatrix: the
files compared are canmatrix's. For each file:
(a) every message and signal as our reader read it equals canmatrix's reading: size, FD, length,
    byte order, signedness, value type, factor, offset, min, max, unit, receivers, multiplexor,
    multiplex switch and ranges, value labels;
(b) FRAMES random payloads per message (half of them with a multiplexor set to one of its
    values) decode to the same signals with the same raw values on both sides;
(c) frames encoded from the same raw values, one multiplexor branch each, are the same bytes
    (not for extended multiplexing, which canmatrix cannot encode).
The same comparisons run on DBC files given as they are (--also; by default canmatrix's own test
files that come with it).
Exit 0 all agree, 1 a difference (each printed, with the file kept), 77 canmatrix not importable.
usage: check_dbc_corpus.py --probe DBC_PROBE [--files N] [--frames N] [--seed N] [--keep DIR] [--also FILE...]
"""
import argparse
import io
import json
import math
import os
import random
import struct
import subprocess
import sys
import tempfile

SKIP = 77
try:
    import logging
    logging.disable(logging.WARNING)  # canmatrix's "xls is not supported" and the like
    import canmatrix
    import canmatrix.formats
except ImportError:
    print("canmatrix is not importable: skipped")
    sys.exit(SKIP)

FACTORS = [1, 1, 1, 0.5, 0.1, 0.25, 0.01, 2, 0.001, 0.00001, 10]
OFFSETS = [0, 0, 0, -40, 100, -1000.5, 0.5]
UNITS = ["", "m", "degC", "km/h", "rad/s"]
NODES = ["ECU", "Valve", "Encoder", "Logger"]
FD_SIZES = [12, 16, 20, 24, 32, 48, 64]
VFRAME = ('BA_DEF_ BO_ "VFrameFormat" ENUM "StandardCAN","ExtendedCAN","reserved","reserved","reserved",'
          '"reserved","reserved","reserved","reserved","reserved","reserved","reserved","reserved","reserved",'
          '"StandardCAN_FD","ExtendedCAN_FD";\nBA_DEF_DEF_ "VFrameFormat" "StandardCAN";\n')


def payload_bits(intel, start, length):
    """The payload bits (8 x byte + bit) a signal covers, least significant first."""
    if intel:
        return [start + k for k in range(length)]
    msb = 8 * (start // 8) + 7 - start % 8
    return [(p // 8) * 8 + 7 - p % 8 for p in reversed(range(msb, msb + length))]


def put(data, intel, start, length, raw):
    for k, b in enumerate(payload_bits(intel, start, length)):
        if (raw >> k) & 1:
            data[b // 8] |= 1 << (b % 8)
        else:
            data[b // 8] &= ~(1 << (b % 8)) & 0xFF


class Generator:
    def __init__(self, rng):
        self.rng = rng
        self.used_ids = set()
        self.n = 0

    def name(self, kind):
        self.n += 1
        return f"{kind}{self.n}"

    def place(self, size, taken, length, intel=None):
        """A start bit where a signal of `length` fits the payload without touching `taken`."""
        r = self.rng
        for _ in range(200):
            le = r.random() < 0.5 if intel is None else intel
            start = r.randrange(8 * size)
            bits = payload_bits(le, start, length)
            if max(bits) < 8 * size and not (set(bits) & taken) and all(0 <= b for b in bits):
                if not le and (8 * (start // 8) + 7 - start % 8) + length > 8 * size:
                    continue
                return le, start, set(bits)
        return None

    def signal(self, size, taken, mux="", length=None, unsigned=False, allow_float=True):
        r = self.rng
        kind = "integer"
        if allow_float and length is None and r.random() < 0.12:
            kind = "float" if r.random() < 0.6 or size < 8 else "double"
        if kind != "integer":
            length = 32 if kind == "float" else 64
        elif length is None:
            length = r.choice([r.randint(1, 16), r.randint(1, 32), r.randint(1, 64)])
        spot = self.place(size, taken, length)
        if spot is None:
            return None
        le, start, bits = spot
        taken |= bits
        signed = kind != "integer" or (not unsigned and r.random() < 0.5)
        factor, offset = (1, 0) if kind != "integer" else (r.choice(FACTORS), r.choice(OFFSETS))
        if kind == "integer":
            lo, hi = (-(1 << (length - 1)), (1 << (length - 1)) - 1) if signed else (0, (1 << length) - 1)
            a, b = lo * factor + offset, hi * factor + offset
            mn, mx = (min(a, b), max(a, b)) if r.random() < 0.8 else (0, 0)
        else:
            mn, mx = -1e30, 1e30
        rcv = ",".join(r.sample(NODES, r.randint(1, 2))) if r.random() < 0.8 else "Vector__XXX"
        s = {"name": self.name("S"), "mux": mux, "start": start, "length": length, "le": le, "signed": signed,
             "kind": kind, "factor": factor, "offset": offset, "min": mn, "max": mx,
             "unit": r.choice(UNITS), "rcv": rcv, "values": {}}
        if kind == "integer" and r.random() < 0.25:
            lo = -(1 << (length - 1)) if signed else 0
            hi = (1 << (length - 1)) - 1 if signed else (1 << length) - 1
            for v in sorted({r.randint(lo, hi) for _ in range(r.randint(1, 4))} | ({0} if lo <= 0 <= hi else set())):
                s["values"][v] = r.choice(["off", "on", "fault", "idle", "run"]) + str(abs(v) % 100)
        return s

    def message(self):
        r = self.rng
        fd = r.random() < 0.2
        size = r.choice(FD_SIZES) if fd else r.choice([1, 2, 4, 6, 8, 8, 8, 8])
        while True:
            ext = r.random() < 0.3
            mid = r.randrange(1 << 29) if ext else r.randrange(1 << 11)
            if (mid, ext) not in self.used_ids:
                self.used_ids.add((mid, ext))
                break
        m = {"name": self.name("M"), "id": mid, "ext": ext, "size": size, "fd": fd,
             "sender": r.choice(NODES), "signals": [], "mulval": []}
        taken = set()
        style = r.choices(["plain", "simple", "extended"], [0.55, 0.3, 0.15])[0]
        if style != "plain" and size >= 2:
            sw = self.signal(size, taken, "M", length=r.randint(2, 6), unsigned=True, allow_float=False)
            if sw:
                m["signals"].append(sw)
                for v in r.sample(range(1 << sw["length"]), min(3, 1 << sw["length"])):
                    branch = set(taken)
                    if style == "extended" and r.random() < 0.5:
                        inner = self.signal(size, branch, f"m{v}M", length=r.randint(2, 4), unsigned=True, allow_float=False)
                        if inner:
                            m["signals"].append(inner)
                            m["mulval"].append((inner["name"], sw["name"], [(v, v)]))
                            for w in r.sample(range(1 << inner["length"]), 2):
                                deep = self.signal(size, set(branch), f"m{w}", allow_float=False)  # one each
                                if deep:
                                    m["signals"].append(deep)
                                    hi = min(w + r.randint(0, 2), (1 << inner["length"]) - 1)
                                    m["mulval"].append((deep["name"], inner["name"], [(w, hi)]))
                            continue
                    for _ in range(r.randint(1, 3)):
                        s = self.signal(size, branch, f"m{v}")  # the branch's signals side by side
                        if s:
                            m["signals"].append(s)
                            if style == "extended":
                                m["mulval"].append((s["name"], sw["name"], [(v, v)]))
        # Signals outside the multiplexing stay clear of every branch's bits.
        for s in m["signals"]:
            taken |= set(payload_bits(s["le"], s["start"], s["length"]))
        for _ in range(r.randint(1 if not m["signals"] else 0, 4)):
            s = self.signal(size, taken)
            if s:
                m["signals"].append(s)
        return m

    def dbc(self, n_messages):
        msgs = [self.message() for _ in range(n_messages)]
        out = ['VERSION "corpus"', "", "NS_ :", "", "BS_:", "", "BU_: " + " ".join(NODES), ""]
        out.append('VAL_TABLE_ Gear 0 "park" 1 "reverse" 2 "neutral" 3 "drive" ;')
        out.append("")
        for m in msgs:
            written = m["id"] | (0x80000000 if m["ext"] else 0)
            out.append(f"BO_ {written} {m['name']}: {m['size']} {m['sender']}")
            for s in m["signals"]:
                mux = f" {s['mux']}" if s["mux"] else ""
                order = "1" if s["le"] else "0"
                sign = "-" if s["signed"] else "+"
                out.append(f' SG_ {s["name"]}{mux} : {s["start"]}|{s["length"]}@{order}{sign} ({s["factor"]!r},{s["offset"]!r}) '
                           f'[{s["min"]!r}|{s["max"]!r}] "{s["unit"]}" {s["rcv"]}')
            out.append("")
        out.append(VFRAME)
        for m in msgs:
            if m["fd"]:
                written = m["id"] | (0x80000000 if m["ext"] else 0)
                out.append(f'BA_ "VFrameFormat" BO_ {written} {15 if m["ext"] else 14};')
        for m in msgs:
            written = m["id"] | (0x80000000 if m["ext"] else 0)
            for s in m["signals"]:
                if s["values"]:
                    pairs = " ".join(f'{v} "{t}"' for v, t in s["values"].items())
                    out.append(f"VAL_ {written} {s['name']} {pairs} ;")
                if s["kind"] != "integer":
                    out.append(f"SIG_VALTYPE_ {written} {s['name']} : {1 if s['kind'] == 'float' else 2};")
            for sig, sw, ranges in m["mulval"]:
                out.append(f"SG_MUL_VAL_ {written} {sig} {sw} " + ", ".join(f"{a}-{b}" for a, b in ranges) + ";")
        return "\n".join(out) + "\n", msgs


def canmatrix_written(text):
    """The DBC as canmatrix writes it after reading `text`."""
    db = canmatrix.formats.loads_flat(text, "dbc", dbcImportEncoding="utf8")
    buf = io.BytesIO()
    canmatrix.formats.dump(db, buf, "dbc", dbcExportEncoding="utf8")
    return buf.getvalue().decode("utf8")


class Checker:
    def __init__(self):
        self.failures = 0

    def same(self, what, ours, theirs):
        if ours != theirs:
            self.failures += 1
            if self.failures <= 40:
                print(f"DIFF {what}: ours {ours!r}, canmatrix {theirs!r}")
        return ours == theirs

    def close(self, what, ours, theirs):
        ok = math.isclose(float(ours), float(theirs), rel_tol=1e-12, abs_tol=1e-300)
        if not ok:
            self.same(what, ours, float(theirs))
        return ok


def cm_type(s):
    return ("double" if s.size == 64 else "float") if s.is_float else "integer"


def cm_mux(s):
    """canmatrix's multiplexing of a signal: (is multiplexor, switch name, ranges)."""
    is_mux = bool(s.is_multiplexer)
    if s.mux_val_grp:
        return is_mux, s.muxer_for_signal, [list(map(int, r)) for r in s.mux_val_grp]
    if s.mux_val is not None:
        return is_mux, None, [[int(s.mux_val), int(s.mux_val)]]
    return is_mux, None, []


def compare_file(path, probe, rng, n_frames, c):
    db = canmatrix.formats.loadp_flat(path, dbcImportEncoding="utf8")
    frames = {(f.arbitration_id.id, bool(f.arbitration_id.extended)): f for f in db.frames}
    requests, plan = {"decode": [], "encode": []}, []
    for (fid, ext), f in sorted(frames.items()):
        size = int(f.size)
        muxers = [s for s in f.signals if s.is_multiplexer]
        for k in range(n_frames):
            data = bytearray(rng.randbytes(size))
            if muxers and k % 2:
                sw = rng.choice(muxers)
                vals = [int(s.mux_val) for s in f.signals if s.mux_val is not None and not s.mux_val_grp]
                vals += [int(r[0]) for s in f.signals for r in s.mux_val_grp if s.muxer_for_signal == sw.name]
                if vals:
                    put(data, sw.is_little_endian, dbc_start(sw), int(sw.size), rng.choice(vals))
            requests["decode"].append({"id": fid, "extended": ext, "data": data.hex()})
            plan.append(("decode", f, bytes(data)))
        if not f.is_complex_multiplexed:
            branches = sorted({int(s.mux_val) for s in f.signals if s.mux_val is not None}) or [None]
            for b in branches:
                values = {}
                for s in f.signals:
                    if s.mux_val is not None and int(s.mux_val) != b:
                        continue
                    if s.is_multiplexer and b is not None:
                        raw = b
                    elif s.is_float:
                        raw = struct.unpack("<f", struct.pack("<f", rng.uniform(-1e6, 1e6)))[0] if s.size == 32 else rng.uniform(-1e12, 1e12)
                    else:
                        n = int(s.size)
                        raw = rng.randrange(-(1 << (n - 1)), 1 << (n - 1)) if s.is_signed else rng.randrange(1 << n)
                    values[s.name] = raw
                requests["encode"].append({"id": fid, "extended": ext, "size": size, "values": values})
                plan.append(("encode", f, values))  # canmatrix's Frame.encode takes raw values too
    with tempfile.NamedTemporaryFile("w", suffix=".json") as req:
        json.dump(requests, req)
        req.flush()
        p = subprocess.run([probe, path], stdin=open(req.name), capture_output=True, text=True)
    if p.returncode != 0:
        c.same(f"{path}: dbc_probe exit", p.returncode, 0)
        print(p.stderr.strip()[:300])
        return
    ours = json.loads(p.stdout)
    mine = {(m["id"], m["extended"]): m for m in ours["messages"]}
    c.same(f"{path}: messages", sorted(mine), sorted(frames))
    for key, f in sorted(frames.items()):
        m = mine.get(key)
        if m is None:
            continue
        where = f"{os.path.basename(path)} {m['name']}"
        c.same(f"{where} size", m["size"], int(f.size))
        c.same(f"{where} fd", m["fd"], bool(f.is_fd))
        theirs = {s.name: s for s in f.signals}
        c.same(f"{where} signals", sorted(s["name"] for s in m["signals"]), sorted(theirs))
        for s in m["signals"]:
            t = theirs.get(s["name"])
            if t is None:
                continue
            v = f"{where}.{s['name']}"
            c.same(f"{v} length", s["length"], int(t.size))
            c.same(f"{v} little endian", s["little_endian"], bool(t.is_little_endian))
            c.same(f"{v} start bit", s["start_bit"], dbc_start(t))
            c.same(f"{v} type", s["type"], cm_type(t))
            if s["type"] == "integer":
                c.same(f"{v} signed", s["signed"], bool(t.is_signed))
            c.close(f"{v} factor", s["factor"], t.factor)
            c.close(f"{v} offset", s["offset"], t.offset)
            c.close(f"{v} min", s["min"], t.min)
            c.close(f"{v} max", s["max"], t.max)
            c.same(f"{v} unit", s["unit"], t.unit)
            c.same(f"{v} receivers", [x for x in s["receivers"] if x != "Vector__XXX"], list(t.receivers))
            is_mux, sw, ranges = cm_mux(t)
            c.same(f"{v} multiplexor", s["multiplexor"], is_mux)
            if sw is not None:
                c.same(f"{v} switch", s["switch"], sw)
            c.same(f"{v} ranges", s["ranges"], ranges)
            c.same(f"{v} labels", s["values"], {str(int(k)): x for k, x in t.values.items()})
    for (kind, f, arg), got in zip([p_ for p_ in plan if p_[0] == "decode"], ours["decoded"]):
        theirs = {k: d.raw_value for k, d in f.decode(arg).items()}
        mine_d = {d["name"]: d["raw"] for d in got}
        where = f"{os.path.basename(path)} {f.name} decode {arg.hex()}"
        if c.same(f"{where}: signals carried", sorted(mine_d), sorted(theirs)):
            for name, raw in mine_d.items():
                t = theirs[name]
                if isinstance(t, float) or isinstance(raw, str) or isinstance(raw, float):
                    both_nan = raw == "nan" and isinstance(t, float) and math.isnan(t)
                    if not both_nan:
                        c.same(f"{where}: {name}", float(raw), float(t))
                else:
                    c.same(f"{where}: {name}", raw, int(t))
    for (kind, f, raw), got in zip([p_ for p_ in plan if p_[0] == "encode"], ours["encoded"]):
        theirs = bytes(f.encode(raw)).hex()
        c.same(f"{os.path.basename(path)} {f.name} encode {raw}", got, theirs)


def dbc_start(s):
    """The start bit as a DBC file writes it (Motorola: the MSB's), from canmatrix's signal."""
    return int(s.get_startbit(bit_numbering=1))  # as canmatrix's DBC writer does


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--probe", required=True)
    ap.add_argument("--files", type=int, default=40)
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--keep", help="write the corpus (ours and canmatrix's files) into this folder")
    shipped = os.path.join(os.path.dirname(canmatrix.__file__), "tests")
    ap.add_argument("--also", nargs="*", help="DBC files compared as they are (default: the DBC files of canmatrix's "
                    f"own tests, {shipped})",
                    default=sorted(os.path.join(shipped, f) for f in os.listdir(shipped) if f.endswith(".dbc"))
                    if os.path.isdir(shipped) else [])
    a = ap.parse_args()
    rng = random.Random(a.seed)
    c = Checker()
    out = a.keep or tempfile.mkdtemp(prefix="dbc_corpus_")
    os.makedirs(out, exist_ok=True)
    features = {"motorola": 0, "intel": 0, "float": 0, "double": 0, "simple mux": 0, "extended mux": 0,
                "value labels": 0, "extended ids": 0, "fd": 0, "messages": 0, "signals": 0}
    for i in range(a.files):
        g = Generator(rng)
        text, msgs = g.dbc(rng.randint(2, 8))
        src = os.path.join(out, f"gen{i:03d}.dbc")
        open(src, "w").write(text)
        written = os.path.join(out, f"canmatrix{i:03d}.dbc")
        open(written, "w").write(canmatrix_written(text))
        for m in msgs:
            features["messages"] += 1
            features["extended ids"] += m["ext"]
            features["fd"] += m["fd"]
            features["extended mux"] += bool(m["mulval"])
            features["simple mux"] += any(s["mux"] == "M" for s in m["signals"]) and not m["mulval"]
            for s in m["signals"]:
                features["signals"] += 1
                features["intel" if s["le"] else "motorola"] += 1
                features["float"] += s["kind"] == "float"
                features["double"] += s["kind"] == "double"
                features["value labels"] += bool(s["values"])
        before = c.failures
        compare_file(written, a.probe, rng, a.frames, c)
        if c.failures > before:
            print(f"  (file kept: {written}, generated from {src})")
    for path in a.also:
        before = c.failures
        compare_file(path, a.probe, rng, a.frames, c)
        print(f"also {path}: {'differs' if c.failures > before else 'agrees'}")
    print("corpus: " + ", ".join(f"{v} {k}" for k, v in features.items()))
    if c.failures:
        print(f"FAIL: {c.failures} difference(s) between our reader and canmatrix")
        return 1
    if not a.keep:
        for f in os.listdir(out):
            os.remove(os.path.join(out, f))
        os.rmdir(out)
    print(f"PASS: {a.files} files, every message, signal, decoded frame and encoded frame agree with canmatrix")
    return 0


if __name__ == "__main__":
    sys.exit(main())
