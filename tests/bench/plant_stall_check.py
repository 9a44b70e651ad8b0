#!/usr/bin/python3
"""Judges tests/bench/plant_stall.sh from its files (what and why: the script's header)."""
import json
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "support"))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import buslog  # noqa: E402
from verdict import check, finish  # noqa: E402

ANSWERS = ("ENC_BOOM", "ENC_ARM", "ENC_BUCKET", "VALVE_STATUS")
MAX_AGE = 32  # periods: the plant's window (16) and host stalls; a backlog's answers span the echo's range
STOP_PERIODS = 200

out, dbc_path = sys.argv[1], sys.argv[2]
dbc = buslog.Dbc(dbc_path)
frames = buslog.read_log(os.path.join(out, "bus.log"), dbc)
plant = json.load(open(os.path.join(out, "plant.json")))
ctrl = json.load(open(os.path.join(out, "controller.json")))

# Each answer's SYNC: the newest one before it with its SyncCycle's low bits (the DBC's width).
mask = {n: (1 << dbc.by_name[n]["signals"]["SyncCycle"]["length"]) - 1 for n in ANSWERS}
newest, ages, answers = None, [], 0
for f in frames:
    if f.name == "SYNC":
        newest = f.raw["Cycle"]
    elif f.name in ANSWERS and newest is not None:
        answers += 1
        ages.append((newest - f.raw["SyncCycle"]) & mask[f.name])
old = [a for a in ages if a > MAX_AGE]
print(f"recorded {len(frames)} frames, {answers} answers; answers by age (periods behind the newest SYNC): "
      + ", ".join(f"{a}: {ages.count(a)}" for a in sorted(set(ages))[:8]) + (" ..." if len(set(ages)) > 8 else ""))
check(answers > 4 * 500, f"the plant answered before and after its stop ({answers} answers)")
check(not old, f"no answer is to a SYNC more than {MAX_AGE} periods old ({len(old)} are; the oldest answer: {max(ages, default=0)})")
outside = plant.get("syncs_outside_window")
check(outside is not None and outside >= STOP_PERIODS // 2,
      f"the plant left {outside} SYNCs unanswered, received over its window before it could answer (the stop: {STOP_PERIODS})")
inserted = ctrl.get("inserted_answers")
check(inserted == 0, f"the controller saw no second answer to any one SYNC (inserted_answers {inserted})")
sys.exit(finish())
