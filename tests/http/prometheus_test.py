"""A real Prometheus scrapes /metrics every second during a replay; its HTTP API must then say that
`up` is 1 and that the frame counter increased. `promtool check metrics` must accept the exposition.
usage: prometheus_test.py OCELLUS SOURCE_DIR WORK_DIR"""

import json
import os
import shutil
import subprocess
import sys
import time
import urllib.parse
import urllib.request

from surface import Ocellus, fail, free_port, skip


def query(port, expr):
    url = f"http://127.0.0.1:{port}/api/v1/query?" + urllib.parse.urlencode({"query": expr})
    with urllib.request.urlopen(url, timeout=10) as r:
        answer = json.load(r)
    if answer.get("status") != "success":
        fail(f"Prometheus query {expr}: {answer}")
    return answer["data"]["result"]


def main():
    binary, source, work = sys.argv[1:4]
    prometheus, promtool = shutil.which("prometheus"), shutil.which("promtool")
    if not prometheus or not promtool:
        skip("prometheus or promtool is not installed")
    shutil.rmtree(work, ignore_errors=True)
    o = Ocellus(binary, source, work)
    prom = None
    try:
        status, headers, body = o.get("/metrics")
        if status != 200 or not headers.get("Content-Type", "").startswith("text/plain; version=0.0.4"):
            fail(f"/metrics: {status} {headers.get('Content-Type')}")
        exposition = os.path.join(work, "metrics.txt")
        with open(exposition, "wb") as f:
            f.write(body)
        check = subprocess.run([promtool, "check", "metrics"], input=body, capture_output=True)
        print(f"promtool check metrics: rc {check.returncode} {check.stdout.decode()}{check.stderr.decode()}")
        if check.returncode != 0:
            fail("promtool does not accept the exposition (saved in " + exposition + ")")

        port = free_port()
        config = os.path.join(work, "prometheus.yml")
        with open(config, "w") as f:
            f.write("global:\n  scrape_interval: 1s\n  scrape_timeout: 900ms\n"
                    "scrape_configs:\n  - job_name: ocellus\n    static_configs:\n"
                    f"      - targets: ['127.0.0.1:{o.port}']\n")
        prom = subprocess.Popen([prometheus, f"--config.file={config}", f"--storage.tsdb.path={work}/tsdb",
                                 f"--web.listen-address=127.0.0.1:{port}"],
                                stdout=subprocess.DEVNULL, stderr=open(os.path.join(work, "prometheus.log"), "w"))
        deadline = time.monotonic() + 40
        first = None
        up = None
        while time.monotonic() < deadline:
            time.sleep(1)
            if prom.poll() is not None:
                fail("prometheus exited; see " + os.path.join(work, "prometheus.log"))
            try:
                up = query(port, 'up{job="ocellus"}')
                frames = query(port, 'ocellus_frames_processed_total{job="ocellus"}')
            except OSError:
                continue  # not listening yet
            if not up or not frames:
                continue
            value = float(frames[0]["value"][1])
            if first is None:
                first = value
            elif value > first and up[0]["value"][1] == "1":
                samples = query(port, 'count_over_time(up{job="ocellus"}[1m])')
                print(f"up = 1, ocellus_frames_processed_total {first:.0f} -> {value:.0f}, "
                      f"{samples[0]['value'][1]} scrapes")
                break
        else:
            fail(f"within 40 s Prometheus did not see up = 1 and a rising frame counter (up {up}, first {first})")
        histogram = query(port, 'ocellus_stage_latency_seconds_count{stage="frame_path"}')
        if not histogram or float(histogram[0]["value"][1]) <= 0:
            fail("Prometheus has no frame_path latency histogram")
    finally:
        if prom is not None:
            prom.terminate()
            try:
                prom.wait(timeout=20)
            except subprocess.TimeoutExpired:
                prom.kill()
        o.check_clean_exit()
    print("ok")


if __name__ == "__main__":
    main()
