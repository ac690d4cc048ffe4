"""The operator surface of the agv mode, end to end: the mode's results (command, obstacles, drives),
the drives' counters on /metrics, and the operator's reset after an e-stop (POST /api/drives/reset):
refused without the token, refused while the e-stop is held, accepted with nothing to clear.
usage: agv_test.py OCELLUS SOURCE_DIR WORK_DIR"""

import json
import os
import shutil
import sys

from surface import Ocellus, TOKEN, fail, wait_for

AGV = '[general]\nmode = "agv"\n[agv]\nmax_disparity = 64\n'
AUTH = {"Authorization": "Bearer " + TOKEN, "Content-Type": "application/json"}


def check_running(o):
    status = o.json("/api/status")
    if status["mode"] != "agv":
        fail(f"mode is {status['mode']}")
    for stage in ("stereo", "floor_obstacles_landmarks", "floor_obstacles_lines"):
        wait_for(f"the mode's {stage} stage on the status", lambda: o.json("/api/status")["stages"].get(stage, {}).get("count"))
    names = [a["name"] for a in status["actions"]]
    if "drives/reset" not in names:
        fail(f"no drives/reset among the actions {names}")
    results = o.json("/api/results")["results"]
    for key in ("command", "estop", "in_corridor", "distance_m", "ttc_s", "obstacles", "landmarks", "floor", "pose",
                "drives"):
        if key not in results:
            fail(f"/api/results has no {key}: {results}")
    wait_for("obstacles in the results", lambda: o.json("/api/results")["results"]["obstacles"])
    box = o.json("/api/results")["results"]["obstacles"][0]
    if len(box["bbox_px"]) != 4 or box["nearest_x_m"] <= 0:
        fail(f"odd obstacle {box}")
    # The bundled approach sees two wall landmarks (ids 3 and 5) from its first frames.
    wait_for("landmarks in the results", lambda: o.json("/api/results")["results"]["landmarks"])
    ids = sorted(l["id"] for l in o.json("/api/results")["results"]["landmarks"])
    if not set(ids) <= {3, 5}:
        fail(f"unexpected landmark ids {ids}")
    wait_for("CAN frames on /metrics", lambda: o.metric("ocellus_can_frames_total") > 0)
    code, _, body = o.get("/metrics")
    if b'ocellus_stage_latency_seconds_count{stage="stereo"}' not in body:
        fail("no stereo stage histogram on /metrics")
    for name in ("ocellus_safety_trips_total", "ocellus_drive_faults_total", "ocellus_drives_tripped",
                 "ocellus_drives_awaiting_reset", "ocellus_drive_resets_total"):
        o.metric(name)
    code, _, _ = o.get("/snapshot.jpg")
    if code != 200:
        fail(f"/snapshot.jpg answered {code}")


def main():
    binary, source, work = sys.argv[1:4]
    shutil.rmtree(work, ignore_errors=True)

    o = Ocellus(binary, source, os.path.join(work, "running"), AGV, recording="agv")
    try:
        check_running(o)
        code, _, body = o.get("/api/drives/reset", {}, "POST", "")
        if code != 401:
            fail(f"reset without the token: {code} {body!r}")
        code, _, body = o.get("/api/drives/reset", AUTH, "POST", "")
        reply = json.loads(body)
        if code != 202 or reply.get("reset") != "nothing to reset":
            fail(f"reset with nothing tripped: {code} {body!r}")
    finally:
        o.check_clean_exit()

    # The scheduled simulated e-stop stays pressed: the reset is refused and the drives stay stopped.
    o = Ocellus(binary, source, os.path.join(work, "estop"), AGV + "sim_estop_frame = 3\n", recording="agv")
    try:
        wait_for("the e-stop in the results", lambda: o.json("/api/results")["results"]["estop"])
        wait_for("the e-stop trip on /metrics", lambda: o.metric("ocellus_drives_tripped") == 1)
        code, _, body = o.get("/api/drives/reset", AUTH, "POST", "")
        if code != 409 or b"still pressed" not in body:
            fail(f"reset with the e-stop held: {code} {body!r}")
        # The drives trip on their own thread: the results show it once their state is published.
        wait_for("the drives stopped in the results", lambda: o.json("/api/results")["results"]["drives"]["tripped"])
        results = o.json("/api/results")["results"]
        if results["command"] != "stop" or not results["drives"]["tripped"]:
            fail(f"not stopped after a refused reset: {results}")
    finally:
        o.check_clean_exit()
    print("agv operator surface: results, metrics and the drive reset checked")


if __name__ == "__main__":
    main()
