"""Helpers of the operator-surface tests: start `ocellus run` on the bundled recording with the
server on a free port, talk HTTP to it, and stop it. Python standard library only."""

import http.client
import json
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time

SKIP = 77
TOKEN = "test-token-0123456789"
LISTEN_RE = re.compile(r"operator surface on http://([0-9.]+):([0-9]+)/")


def fail(message):
    print("FAIL: " + message, flush=True)
    sys.exit(1)


def skip(message):
    print("SKIP: " + message, flush=True)
    sys.exit(SKIP)


def wait_for(what, predicate, timeout=30):
    """The first true value of predicate(), polled every 0.2 s; fails the test after `timeout` s."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.2)
    fail("timed out waiting for " + what)


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Ocellus:
    """`ocellus run` on a bundled recording (tests/data/recordings/default unless told; an absolute
    path is any input), paced and looping, with --http-port 0; camera_toml adds [camera] keys."""

    def __init__(self, binary, source_dir, work_dir, extra_toml="", env=None, recording="default", camera_toml=""):
        os.makedirs(work_dir, exist_ok=True)
        self.work_dir = work_dir
        self.config = os.path.join(work_dir, "ocellus.toml")
        source = recording if os.path.isabs(recording) else f"{source_dir}/tests/data/recordings/{recording}"
        with open(self.config, "w") as f:
            f.write(
                "[camera]\n"
                'backend = "replay"\n'
                f'input = "{source}"\n'
                + camera_toml +
                "[replay]\n"
                "realtime = true\n"
                "loop = true\n"
                "[http]\n"
                f'token = "{TOKEN}"\n'
                f'record_dir = "{work_dir}/recordings"\n' + extra_toml)
        self.log = []
        self.proc = subprocess.Popen([binary, "run", "--config", self.config, "--http-port", "0"],
                                     stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                                     env=dict(os.environ, **(env or {})))
        self.port = None
        deadline = time.monotonic() + 30
        while self.port is None:
            line = self.proc.stderr.readline()
            if not line:
                fail("ocellus exited before serving: " + "".join(self.log))
            self.log.append(line)
            m = LISTEN_RE.search(line)
            if m:
                self.host, self.port = m.group(1), int(m.group(2))
            if time.monotonic() > deadline:
                fail("ocellus did not report its port")
        self._drain = threading.Thread(target=self._read_log, daemon=True)
        self._drain.start()
        # Wait for the first preview image, so every test starts with a running pipeline.
        deadline = time.monotonic() + 30
        while self.get("/snapshot.jpg")[0] != 200:
            if time.monotonic() > deadline:
                fail("no preview image within 30 s")
            time.sleep(0.1)

    def _read_log(self):
        for line in self.proc.stderr:
            self.log.append(line)

    def url(self, path):
        return f"http://{self.host}:{self.port}{path}"

    def get(self, path, headers=None, method="GET", body=None, timeout=10):
        conn = http.client.HTTPConnection(self.host, self.port, timeout=timeout)
        try:
            conn.request(method, path, body=body, headers=headers or {})
            r = conn.getresponse()
            return r.status, dict(r.getheaders()), r.read()
        finally:
            conn.close()

    def json(self, path):
        status, _, body = self.get(path)
        if status != 200:
            fail(f"GET {path}: {status} {body[:200]!r}")
        return json.loads(body)

    def metric(self, name):
        """The value of an unlabelled sample (or the sum over its labels) in /metrics."""
        status, _, body = self.get("/metrics")
        if status != 200:
            fail(f"/metrics answered {status}")
        total, found = 0.0, False
        for line in body.decode().splitlines():
            if line.startswith(name + " ") or line.startswith(name + "{"):
                total += float(line.rsplit(" ", 1)[1])
                found = True
        if not found:
            fail(f"/metrics has no {name}")
        return total

    def rss_bytes(self):
        with open(f"/proc/{self.proc.pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) * 1024
        return 0

    def stop(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
                fail("ocellus did not stop within 20 s of SIGTERM")
        self._drain.join(timeout=5)
        return self.proc.returncode

    def check_clean_exit(self):
        rc = self.stop()
        text = "".join(self.log)
        if rc != 0:
            fail(f"ocellus exited with {rc}:\n{text[-3000:]}")
        if "ERROR: AddressSanitizer" in text or "runtime error:" in text:
            fail("sanitizer report:\n" + text[-5000:])


def percentile(values, p):
    if not values:
        return 0.0
    s = sorted(values)
    rank = max(1, min(len(s), int(-(-p * len(s) // 100))))
    return s[rank - 1]
