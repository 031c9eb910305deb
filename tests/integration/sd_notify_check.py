#!/usr/bin/env python3
"""sd_notify protocol of terraloc-server, without systemd: listens on a UNIX
datagram socket passed as NOTIFY_SOCKET (with WATCHDOG_USEC set, as systemd
does for WatchdogSec=), starts the server with the deployed config, and checks
READY=1 (with /readyz already 200 at that moment), WATCHDOG=1 keep-alives,
and STOPPING=1 + exit status 0 on SIGTERM.
Usage: sd_notify_check.py SERVER_BIN CONFIG DOMAIN PORT OUTDIR"""
import os, signal, socket, subprocess, sys, tempfile, time, urllib.request

server, config, domain, port, out = sys.argv[1:6]
os.makedirs(out, exist_ok=True)
sock_dir = tempfile.mkdtemp(prefix="terraloc-notify-")
path = os.path.join(sock_dir, "notify.sock")
sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
sock.bind(path)
sock.settimeout(0.5)

env = dict(os.environ, NOTIFY_SOCKET=path, WATCHDOG_USEC="2000000")
log = open(os.path.join(out, "server.log"), "w")
proc = subprocess.Popen([server, "--config", config, "--domain", domain, "--http-address", "127.0.0.1",
                         "--http-port", port, "--log-level", "info"], env=env, stdout=log, stderr=log)


def fail(msg):
    print("FAIL:", msg)
    proc.kill()
    sys.exit(1)


def readyz():
    try:
        return urllib.request.urlopen(f"http://127.0.0.1:{port}/readyz", timeout=1).status
    except Exception as e:  # 503 raises HTTPError, no listener URLError
        return getattr(e, "code", None)


def wait_for(word, timeout_s):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            msg = sock.recv(4096).decode()
        except socket.timeout:
            if proc.poll() is not None:
                fail(f"server exited ({proc.returncode}) before {word}")
            continue
        print("notify:", msg.replace("\n", " | "))
        if word in msg.split("\n"):
            return msg
    fail(f"no {word} within {timeout_s} s")


t0 = time.monotonic()
msg = wait_for("READY=1", 30)
print(f"READY=1 after {time.monotonic() - t0:.2f} s")
if not any(line.startswith("STATUS=") for line in msg.split("\n")):
    fail("READY=1 without STATUS=")
code = readyz()
if code != 200:
    fail(f"/readyz answered {code} after READY=1")
# WatchdogSec=2s -> a keep-alive at least every second.
t1 = time.monotonic()
wait_for("WATCHDOG=1", 3)
wait_for("WATCHDOG=1", 3)
print(f"two WATCHDOG=1 within {time.monotonic() - t1:.2f} s")
proc.send_signal(signal.SIGTERM)
wait_for("STOPPING=1", 10)
rc = proc.wait(timeout=30)
if rc != 0:
    fail(f"exit status {rc} after SIGTERM")
print("ok: READY/WATCHDOG/STOPPING, exit 0")
