#!/usr/bin/env python3
"""Idle connections against a real terraloc-server: 64, then 200 TCP
connections that send nothing, then /healthz must answer within 10 s (before
the connection limits it took over 30 s with 64); beyond http.max_connections
(default 256) the excess is closed at once and counted in /metrics; POST to a
GET endpoint is 405 with Allow. Loopback only; every loop bounded.
Usage: ops_http_idle_check.py SERVER_BIN DDS DOMAIN PORT OUTDIR"""
import os
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request

server_bin, dds, domain, port, out = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4]), sys.argv[5]
os.makedirs(out, exist_ok=True)
url = f"http://127.0.0.1:{port}"
log = open(os.path.join(out, "server.log"), "w")
srv = subprocess.Popen([server_bin, "--dds", dds, "--domain", domain, "--http-port", str(port)],
                       stdout=log, stderr=subprocess.STDOUT)


def fail(msg):
    print("FAIL:", msg)
    srv.terminate()
    srv.wait(timeout=30)
    sys.exit(1)


def get(path, timeout=30.0, method="GET"):
    req = urllib.request.Request(url + path, method=method, data=b"x" if method != "GET" else None)
    try:
        with urllib.request.urlopen(req, timeout=timeout) as r:
            return r.status, r.read().decode(), dict(r.headers)
    except urllib.error.HTTPError as e:
        return e.code, e.read().decode(), dict(e.headers)


for _ in range(100):  # up to ~10 s for the server to come up
    try:
        if get("/readyz", 1.0)[0] == 200:
            break
    except OSError:
        pass
    time.sleep(0.1)
else:
    fail("server not ready")

idle = []
for n in (64, 200):
    while len(idle) < n:
        idle.append(socket.create_connection(("127.0.0.1", port), timeout=5))
    time.sleep(0.3)
    t0 = time.monotonic()
    try:
        status, body, _ = get("/healthz", 30.0)
    except OSError as e:
        fail(f"/healthz with {n} idle connections: {e}")
    dt = time.monotonic() - t0
    print(f"{n} idle connections: /healthz {status} in {dt:.3f} s")
    if status != 200 or body != "ok\n" or dt > 10.0:
        fail(f"/healthz with {n} idle connections: {status} after {dt:.1f} s")

# 100 more: 256 open at most, the rest closed at accept (EOF at once), counted.
extra = [socket.create_connection(("127.0.0.1", port), timeout=5) for _ in range(100)]
closed = 0  # closed at once: EOF within 2 s (the accepted ones stay open for idle_timeout_s, 5 s)
deadline = time.monotonic() + 2.0
for s in extra:
    s.settimeout(max(0.05, deadline - time.monotonic()))
    try:
        closed += s.recv(1) == b""
    except ConnectionResetError:
        closed += 1
    except socket.timeout:
        pass  # still open: accepted within the limit
for s in idle + extra:
    s.close()
if closed < 40:
    fail(f"only {closed} of 100 connections beyond the limit were closed")
refused = 0
for _ in range(50):  # the idle ones drain within http.idle_timeout_s (5 s)
    try:
        metrics = get("/metrics", 5.0)[1]
        refused = int(next(l.split()[1] for l in metrics.splitlines()
                           if l.startswith("terraloc_http_connections_refused_total ")))
        break
    except (OSError, StopIteration):
        time.sleep(0.2)
print(f"closed at once beyond the limit: {closed}, counted: {refused}")
if refused < closed:
    fail(f"terraloc_http_connections_refused_total {refused} < {closed} closed")

status, _, headers = get("/healthz", 10.0, method="POST")
if status != 405 or headers.get("Allow") != "GET, HEAD":
    fail(f"POST /healthz gave {status}, Allow {headers.get('Allow')}")
srv.send_signal(2)
if srv.wait(timeout=60) != 0:
    fail("server exit status")
print("ok:", dds)
