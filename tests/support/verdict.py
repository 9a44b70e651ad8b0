"""The test scripts' verdict: one "ok: ..." or "FAIL: ..." line per check, then a summary line
(ctest fails a test whose output says FAIL)."""

failed = 0


def check(ok, what):
    """Prints the check's line; returns ok, so that a check can guard the ones that need it."""
    global failed
    print(("ok: " if ok else "FAIL: ") + what)
    failed += 0 if ok else 1
    return ok


def finish():
    """The summary line, and the exit status: 0 when every check passed."""
    print(f"{'FAIL' if failed else 'PASS'}: {failed} check(s) failed")
    return 1 if failed else 0
