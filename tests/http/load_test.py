"""Load on the operator surface must not slow the frame path.

Alternating phases with no client and with 20 MJPEG clients (one of them never reads) measure the
frame-path latency (the mode's processing plus the surface's hook, per frame, from /api/latency);
the p99 with clients must be less than 5 % above the p99 without, in the same run. Then wrk runs
against /metrics and /snapshot.jpg for a bounded time while the streams stay open: the server must
keep answering, and the process's resident memory must stay bounded. The figures are printed.
The load generators (this script, its clients and wrk) run at a lower CPU priority than ocellus,
as a client on another machine would not compete for ocellus's CPU at all.
usage: load_test.py OCELLUS SOURCE_DIR WORK_DIR"""

import os
import re
import shutil
import socket
import subprocess
import sys
import threading
import time

from surface import Ocellus, fail, percentile, skip

CLIENTS = 20
PHASE_S = 1.5
ROUNDS = 6
ATTEMPTS = 2
# The goal is 5 %. Sanitizer builds (the CI's debug build) run the frame path several times slower and the
# 20 clients' threads compete with it for the CPU's two cores, so there the test is given a wider bound
# through OCELLUS_P99_RISE_LIMIT (set in tests/http/CMakeLists.txt) that still catches a blocked pipeline.
MAX_P99_RISE = float(os.environ.get("OCELLUS_P99_RISE_LIMIT", "0.05"))
WRK_SECONDS = 4
WRK_CONNECTIONS = 8
MAX_RSS_GROWTH_BYTES = 32 << 20
# AddressSanitizer's allocator keeps per-thread caches (the server has up to 64 workers) and a quarantine.
MAX_RSS_GROWTH_BYTES_ASAN = 128 << 20
MAX_STATUS_WAIT_S = 2.0


class StreamClient(threading.Thread):
    def __init__(self, o, read):
        super().__init__(daemon=True)
        self.sock = socket.socket()
        if not read:
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        self.sock.settimeout(10)
        self.sock.connect((o.host, o.port))
        self.sock.sendall(b"GET /stream.mjpg?camera=0 HTTP/1.1\r\nHost: x\r\n\r\n")
        self.read = read
        self.bytes = 0
        self.parts = 0
        self.stop = False

    def run(self):
        if not self.read:
            return
        tail = b""
        while not self.stop:
            try:
                chunk = self.sock.recv(1 << 16)
            except OSError:
                return
            if not chunk:
                return
            self.bytes += len(chunk)
            self.parts += (tail + chunk).count(b"--ocellusframe\r\n")
            tail = chunk[-20:]

    def close(self):
        self.stop = True
        try:
            self.sock.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass
        self.sock.close()


def frame_path_samples(o, seconds):
    before = o.json("/api/latency?last=1")["total"]
    time.sleep(seconds)
    after = o.json("/api/latency?last=1")["total"]
    n = min(after - before, 4096)
    if n < 10:
        fail(f"only {n} frames in {seconds} s")
    return o.json(f"/api/latency?last={n}")["frame_path_ms"]


def compare(o):
    quiet, loaded, clients = [], [], []
    for _ in range(ROUNDS):
        quiet += frame_path_samples(o, PHASE_S)
        clients = [StreamClient(o, read=(i != 0)) for i in range(CLIENTS)]
        for c in clients:
            c.start()
        time.sleep(0.5)  # let every stream start
        streams = o.metric("ocellus_http_streams")
        loaded += frame_path_samples(o, PHASE_S)
        parts = [c.parts for c in clients[1:]]
        for c in clients:
            c.close()
        if streams != CLIENTS:
            fail(f"{streams} streams connected, want {CLIENTS}")
        # Fairness, not speed (the rate depends on the machine's load): no reading client starves
        # while the others are served.
        median = sorted(parts)[len(parts) // 2]
        if min(parts) < max(2, median / 3):
            fail(f"a reading client got only {min(parts)} images in {PHASE_S} s (median {median}): {parts}")
        time.sleep(0.5)  # let the streams end before the next quiet phase
    p99_quiet, p99_loaded = percentile(quiet, 99), percentile(loaded, 99)
    return p99_quiet, p99_loaded, percentile(quiet, 50), percentile(loaded, 50), len(quiet), len(loaded)


def run_wrk(wrk, o, path):
    r = subprocess.run([wrk, "-t2", f"-c{WRK_CONNECTIONS}", f"-d{WRK_SECONDS}s", "--timeout", "2s", o.url(path)],
                       capture_output=True, text=True, timeout=WRK_SECONDS + 30)
    if r.returncode != 0:
        fail(f"wrk {path}: {r.stderr}")
    m = re.search(r"Requests/sec:\s+([0-9.]+)", r.stdout)
    non2xx = re.search(r"Non-2xx or 3xx responses:\s+([0-9]+)", r.stdout)
    errors = re.search(r"Socket errors:.*", r.stdout)
    return float(m.group(1)), int(non2xx.group(1)) if non2xx else 0, errors.group(0) if errors else ""


def main():
    binary, source, work = sys.argv[1:4]
    wrk = shutil.which("wrk")
    if not wrk:
        skip("wrk is not installed")
    shutil.rmtree(work, ignore_errors=True)
    # A sanitizer build keeps freed memory in a quarantine (256 MiB by default) that would hide or
    # fake growth; a small one lets the resident size show what the server really holds.
    asan = os.environ.get("ASAN_OPTIONS", "")
    o = Ocellus(binary, source, work, env={"ASAN_OPTIONS": (asan + ":" if asan else "") + "quarantine_size_mb=8"})
    os.nice(15)  # the load generators yield to ocellus (started above at normal priority)
    try:
        time.sleep(1.0)
        rss_start = o.rss_bytes()
        for attempt in range(1, ATTEMPTS + 1):
            p99_q, p99_l, p50_q, p50_l, n_q, n_l = compare(o)
            rise = p99_l / p99_q - 1.0
            print(f"attempt {attempt}: frame-path p99 {p99_q:.3f} ms without clients ({n_q} frames), "
                  f"{p99_l:.3f} ms with {CLIENTS} MJPEG clients ({n_l} frames): {100 * rise:+.1f} %; "
                  f"p50 {p50_q:.3f} / {p50_l:.3f} ms", flush=True)
            if rise < MAX_P99_RISE:
                break
        else:
            fail(f"frame-path p99 rose by {100 * rise:.1f} % with {CLIENTS} clients (limit {100 * MAX_P99_RISE} %)")

        # wrk while 20 streams (one stalled) stay open; the status page must keep answering.
        clients = [StreamClient(o, read=(i != 0)) for i in range(CLIENTS)]
        for c in clients:
            c.start()
        worst_status_s = [0.0]
        done = threading.Event()

        def probe():
            while not done.is_set():
                t0 = time.monotonic()
                status, _, _ = o.get("/api/status", timeout=10)
                worst_status_s[0] = max(worst_status_s[0], time.monotonic() - t0)
                if status != 200:
                    worst_status_s[0] = float("inf")
                time.sleep(0.2)

        prober = threading.Thread(target=probe, daemon=True)
        prober.start()
        figures = {}
        for path in ("/metrics", "/snapshot.jpg"):
            rps, non2xx, errors = run_wrk(wrk, o, path)
            figures[path] = rps
            print(f"wrk {path}: {rps:.0f} requests/s, {non2xx} non-2xx {errors}", flush=True)
            if non2xx:
                fail(f"wrk {path}: {non2xx} non-2xx answers")
        done.set()
        prober.join()
        rss_end = o.rss_bytes()
        parts = sorted(c.parts for c in clients[1:])
        stalled_failures = o.metric("ocellus_http_stream_write_failures_total")
        for c in clients:
            c.close()
        print(f"status page during wrk: slowest answer {worst_status_s[0]:.3f} s; stream clients got "
              f"{parts[0]}..{parts[-1]} images; stream write failures {stalled_failures:.0f}")
        print(f"resident memory: {rss_start / 2**20:.1f} MiB before, {rss_end / 2**20:.1f} MiB after load")
        if worst_status_s[0] > MAX_STATUS_WAIT_S:
            fail(f"/api/status took {worst_status_s[0]:.2f} s under load")
        with open(f"/proc/{o.proc.pid}/maps") as f:
            limit = MAX_RSS_GROWTH_BYTES_ASAN if "libasan" in f.read() else MAX_RSS_GROWTH_BYTES
        if rss_end - rss_start > limit:
            fail(f"resident memory grew by {(rss_end - rss_start) / 2**20:.1f} MiB under load")
        time.sleep(1.0)
        if o.metric("ocellus_http_streams") != 0:
            fail("streams are still counted after every client left")
    finally:
        o.check_clean_exit()
    print("ok")


if __name__ == "__main__":
    main()
