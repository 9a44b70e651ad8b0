"""Shared by the interop checks: running canlog_sample, requiring a tool, collecting differences.

A missing tool or module is a failure (exit 1) naming the Debian package that provides it:
tools/setup.sh installs them all. The checks never skip silently.
"""
import json
import os
import shutil
import subprocess
import sys
import tempfile


class Check:
    """Collects differences; prints the first ones and a summary line."""

    def __init__(self, name):
        self.name = name
        self.errors = []
        self.compared = 0

    def same(self, what, ours, theirs, other="theirs"):
        if ours != theirs:
            self.errors.append(f"{what}: ours {ours!r}, {other} {theirs!r}")

    def fail(self, what):
        self.errors.append(what)

    def finish(self, summary):
        for e in self.errors[:40]:
            print("DIFF", e)
        if len(self.errors) > 40:
            print(f"... and {len(self.errors) - 40} more")
        verdict = "all agree" if not self.errors else f"{len(self.errors)} differences"
        print(f"{self.name}: {summary}: {verdict}")
        return 1 if self.errors else 0


def missing(what, package, detail=""):
    print(f"FAIL: {what} is not available{(' (' + detail + ')') if detail else ''}; "
          f"install the Debian package {package} (bash tools/setup.sh installs it)")
    sys.exit(1)


def require_tool(exe, package):
    path = shutil.which(exe)
    if path is None:
        missing(f"'{exe}'", package)
    return path


def run(cmd, **kw):
    r = subprocess.run(cmd, capture_output=True, text=True, **kw)
    if r.returncode != 0:
        tail = "\n".join(r.stdout.splitlines()[-5:])
        print(f"FAIL: {' '.join(map(str, cmd))} exited {r.returncode}\n{tail}\n{r.stderr}")
        sys.exit(1)
    return r.stdout


def dump(sample, log, *options):
    """Our reader's view of a log: one dict per frame (canlog_sample dump [options] LOG)."""
    return [json.loads(line) for line in run([sample, "dump", *options, log]).splitlines()]


def workdir(tag):
    return tempfile.mkdtemp(prefix=f"exc_interop_{tag}_")


def cleanup(path, ok):
    # Kept on failure for a look; removed when all agree.
    if ok:
        shutil.rmtree(path, ignore_errors=True)
    else:
        print(f"files kept in {path}")


def us(seconds_text):
    """A decimal seconds text to integer microseconds, exactly (no float rounding)."""
    s = seconds_text.strip()
    whole, _, frac = s.partition(".")
    frac = (frac + "000000")[:6] if len(frac) <= 6 else frac
    if len(frac) > 6:
        # More digits than us: must be zeros below the microsecond (tshark prints ns).
        if int(frac[6:] or "0") != 0:
            raise ValueError(f"{seconds_text}: not a whole microsecond")
        frac = frac[:6]
    return int(whole or "0") * 1000000 + int(frac)


def main_wrapper(fn):
    try:
        sys.exit(fn())
    except SystemExit:
        raise
    except Exception as e:  # noqa: BLE001 - report any crash as a failure with its reason
        import traceback
        traceback.print_exc()
        print(f"FAIL: {type(e).__name__}: {e}")
        sys.exit(1)


__all__ = ["Check", "missing", "require_tool", "run", "dump", "workdir", "cleanup", "us", "main_wrapper", "os"]
