#!/usr/bin/python3
"""Bad input to excavator_view's HTTP side is refused with a message, counted by the status code,
and never crashes it: paths outside the page, bad query parameters, an overlong URL, a malformed
request line, a log upload that is no log, more live pages than --max-clients, a read-only view's
upload, and a non-loopback --bind without --allow-remote. After each the server still answers;
a SIGTERM then ends an open live stream cleanly.
usage: http_input.py <bin dir> <port>"""
import http.client
import os
import socket
import subprocess
import sys
import tempfile
import time

BIN, PORT = sys.argv[1], int(sys.argv[2])
HUB = PORT  # the UDP hub's port (another namespace than the TCP page)
failed = 0


def check(ok, what):
    global failed
    print(("ok: " if ok else "FAIL: ") + what)
    failed += 0 if ok else 1


def request(method, path, body=None, timeout=5):
    c = http.client.HTTPConnection("127.0.0.1", PORT, timeout=timeout)
    c.request(method, path, body=body)
    r = c.getresponse()
    data = r.read(4096)
    c.close()
    return r.status, data.decode("utf-8", "replace")


def start_view(*args):
    p = subprocess.Popen([f"{BIN}/excavator_view", "--listen", str(PORT), *args], stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, text=True)
    line = p.stdout.readline()
    if "http://" not in line:
        p.kill()
        raise SystemExit(f"FAIL: excavator_view did not start: {line}{p.stdout.read()}")
    return p


def alive(p, what):
    s, _ = request("GET", "/api/info")
    check(p.poll() is None and s == 200, f"{what}: the view still runs and answers")


hub = subprocess.Popen([f"{BIN}/udp_bus_hub", "--listen", f"127.0.0.1:{HUB}"], stdout=subprocess.PIPE, text=True)
hub.stdout.readline()
view = start_view("--bus", f"udp:127.0.0.1:{HUB}", "--max-clients", "4")
try:
    s, body = request("GET", "/")
    check(s == 200 and "<title>" in body, f"GET / serves the page ({s})")
    for path in ("/../../etc/passwd", "/%2e%2e/%2e%2e/etc/passwd", "/lib/../../../etc/passwd", "/nosuch", "/api/nosuch"):
        s, body = request("GET", path)
        check(s in (400, 404) and "root:" not in body, f"GET {path}: refused ({s})")
    for q, name in (("after=abc", "after"), ("after=-1", "after"), ("after=99999999999999999999999", "after"),
                    ("limit=1e3", "limit"), ("source=foo", "source")):
        s, body = request("GET", "/api/samples?" + q)
        check(s == 400 and name in body, f"GET /api/samples?{q}: 400 naming '{name}' ({s}: {body.strip()[:70]!r})")
    s, body = request("GET", "/api/samples?source=log")
    check(s == 404 and "no log" in body, f"a log's samples without a log loaded: 404 ({body.strip()[:60]!r})")
    s, _ = request("GET", "/" + "a" * 100000)
    check(s in (400, 414), f"a 100 kB URL: refused ({s})")
    alive(view, "after the long URL")
    raw = socket.create_connection(("127.0.0.1", PORT), timeout=5)
    raw.sendall(b"\x00\xff garbage \r\n\r\n")
    reply = raw.recv(100)
    raw.close()
    check(reply == b"" or reply.startswith(b"HTTP/1.1 400"), f"a malformed request line: {reply[:20]!r}")
    alive(view, "after the malformed request")
    s, body = request("POST", "/api/log", body=b"\x00\x01 this is no candump log\n" * 100)
    check(s == 400 and "not a candump -L log" in body, f"an upload that is no log: 400 ({body.strip()[:70]!r})")
    s, body = request("POST", "/api/log", body=b"")
    check(s == 400, f"an empty upload: 400 ({body.strip()[:60]!r})")
    s, body = request("POST", "/api/log?name=%ff%fe%00" + "n" * 300, body=b"(0000000001.000000) udp0 080#000000000000\n")
    s2, info = request("GET", "/api/info")
    check(s == 200 and s2 == 200 and '"name":"???' in info,
          f"an upload named with bytes that are no text: shown as '?' ({s}, then /api/info {s2})")
    # Live pages: --max-clients 4 streams at once; the fifth is refused, and a freed place is reused.
    streams = []
    for _ in range(4):
        c = http.client.HTTPConnection("127.0.0.1", PORT, timeout=5)
        c.request("GET", "/events")
        r = c.getresponse()
        streams.append((c, r))
    check(all(r.status == 200 for c, r in streams), "four live pages stream")
    s, body = request("GET", "/events")
    check(s == 503 and "max-clients" in body, f"the fifth: 503 ({body.strip()[:60]!r})")
    alive(view, "with four streams open")
    for c, r in streams:
        c.close()
    time.sleep(0.5)
    c = http.client.HTTPConnection("127.0.0.1", PORT, timeout=5)
    c.request("GET", "/events")
    check(c.getresponse().status == 200, "a place freed by a closed page is taken again")
    c.close()
    # Many connections at once that send nothing (each holds a server thread until its timeout).
    idle = [socket.create_connection(("127.0.0.1", PORT)) for _ in range(64)]
    time.sleep(0.2)
    for sck in idle:
        sck.close()
    time.sleep(0.2)
    alive(view, "after 64 idle connections")
    # A stop ends an open live stream cleanly: its last event is "end", then the chunked body's
    # last chunk (a body cut short is what a browser reports as an error). A page's idle kept-alive
    # connection holds the stop up for 1 s at most (httplib's default would be 5 s).
    idle = http.client.HTTPConnection("127.0.0.1", PORT, timeout=5)
    idle.request("GET", "/api/info")
    idle.getresponse().read()
    c = http.client.HTTPConnection("127.0.0.1", PORT, timeout=5)
    c.request("GET", "/events")
    r = c.getresponse()
    first = r.read(16)
    t0 = time.monotonic()
    view.terminate()
    try:
        rest = r.read()
        ended = b"\nevent: end\ndata: {" in first + rest
        check(ended, f"SIGTERM with a live page open: the stream's last event is 'end' ({(first + rest)[-120:]!r})")
    except http.client.IncompleteRead as e:
        check(False, f"SIGTERM with a live page open: the stream was cut short ({e!r})")
    rc = view.wait(10)
    stop_s = time.monotonic() - t0
    check(rc == 0 and stop_s < 3, f"and then it stops, exit status {rc}, {stop_s:.2f} s after SIGTERM (under 3 s) "
                                  "with an idle connection open")
    c.close()
    idle.close()
finally:
    if view.poll() is None:
        view.terminate()
        check(view.wait(10) == 0, "SIGTERM stops it, exit status 0")

# Anything but loopback needs --allow-remote; then the page says read-only and refuses uploads.
p = subprocess.run([f"{BIN}/excavator_view", "--listen", str(PORT), "--bind", "0.0.0.0", "--log", os.devnull],
                   capture_output=True, text=True, timeout=10)
check(p.returncode == 2 and "--allow-remote" in p.stderr, f"--bind 0.0.0.0 alone: exit {p.returncode}, {p.stderr.strip()[:80]!r}")
with tempfile.NamedTemporaryFile("w", suffix=".log") as log:
    log.write("(0000000001.000000) udp0 080#000000000000\n")
    log.flush()
    view = start_view("--bind", "0.0.0.0", "--allow-remote", "--log", log.name)
    try:
        s, body = request("GET", "/api/info")
        check(s == 200 and '"read_only":true' in body, "a remote view says read-only")
        s, body = request("POST", "/api/log", body=b"(0000000001.000000) udp0 080#000000000000\n")
        check(s == 403 and "read-only" in body, f"and refuses uploads: {s}")
    finally:
        view.terminate()
        view.wait(10)
hub.terminate()
hub.wait(10)
print(f"{'FAIL' if failed else 'PASS'}: {failed} check(s) failed")
sys.exit(1 if failed else 0)
