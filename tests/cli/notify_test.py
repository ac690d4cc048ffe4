#!/usr/bin/env python3
"""Checks the sd_notify protocol of `ocellus run` the way systemd sees it: a datagram socket in
NOTIFY_SOCKET, WATCHDOG_USEC set, a realtime replay of the bundled recording, then SIGTERM.
Expects READY=1 (after the first frame), WATCHDOG=1 while frames flow, STATUS= lines with fps and
drops, STOPPING=1, exit status 0, and the stop within one second of the signal.

usage: notify_test.py OCELLUS SOURCE_DIR"""
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time

ocellus, src = sys.argv[1], sys.argv[2]
work = tempfile.mkdtemp()
sock_path = os.path.join(work, "notify")
sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
sock.bind(sock_path)
sock.settimeout(0.2)

config = os.path.join(work, "live.toml")
with open(config, "w") as f:
    f.write('[camera]\nbackend = "replay"\ninput = "%s/tests/data/recordings/default"\n'
            '[replay]\nrealtime = true\nloop = true\n' % src)

# The leak check at exit of a sanitizer build takes a while and is not part of the shutdown; the unit
# tests check for leaks.
# ThreadSanitizer likewise sleeps a second at exit (atexit_sleep_ms) before its final report.
tsan = os.environ.get("TSAN_OPTIONS", "")
env = dict(os.environ, NOTIFY_SOCKET=sock_path, WATCHDOG_USEC="2000000", ASAN_OPTIONS="detect_leaks=0",
           TSAN_OPTIONS=(tsan + " " if tsan else "") + "atexit_sleep_ms=0")
proc = subprocess.Popen([ocellus, "-q", "run", "--config", config], env=env)

messages = []
# Start-up time depends on the build and the load; count from READY=1.
deadline = time.monotonic() + 60.0
while "READY=1" not in messages and time.monotonic() < deadline and proc.poll() is None:
    try:
        messages.append(sock.recv(4096).decode())
    except socket.timeout:
        pass
start = time.monotonic()
while time.monotonic() - start < 3.0:
    try:
        messages.append(sock.recv(4096).decode())
    except socket.timeout:
        pass
t_signal = time.monotonic()
proc.send_signal(signal.SIGTERM)
rc = proc.wait(timeout=10)
stop_s = time.monotonic() - t_signal
while True:
    try:
        messages.append(sock.recv(4096).decode())
    except socket.timeout:
        break

lines = [line for m in messages for line in m.split("\n")]
print("received:", sorted(set(l.split("=")[0] for l in lines)), "stop took %.3f s" % stop_s)
failures = []
if "READY=1" not in lines:
    failures.append("no READY=1")
if lines.count("WATCHDOG=1") < 4:
    failures.append("only %d WATCHDOG=1 in 3 s with a 2 s watchdog" % lines.count("WATCHDOG=1"))
status = [l for l in lines if l.startswith("STATUS=")]
if not status or "fps" not in status[-1] or "dropped" not in status[-1]:
    failures.append("no STATUS= line with fps and drops: %r" % status[-1:])
else:
    print(status[-1])
if "STOPPING=1" not in lines:
    failures.append("no STOPPING=1")
if "READY=1" in lines and "WATCHDOG=1" in lines and lines.index("WATCHDOG=1") < lines.index("READY=1"):
    failures.append("WATCHDOG=1 before READY=1")
if rc != 0:
    failures.append("exit status %d after SIGTERM" % rc)
if stop_s >= 1.0:
    failures.append("stop took %.2f s" % stop_s)
if failures:
    print("FAIL:", "; ".join(failures))
    sys.exit(1)
print("PASS")
