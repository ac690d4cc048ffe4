"""The operator surface of the head mode, end to end: the overlay's results (tracker box, gaze target,
joint angles), and the control endpoints POST /api/head/home, /api/head/move and /api/head/reset: refused without the
token, bad bodies refused with 400 naming the field, accepted moves executed by the mode (the joint
reaches the target; the eye joints are not driven by the gaze, so a move of left_pan stays), a home
of one joint executed and the head homed again.
usage: head_test.py OCELLUS SOURCE_DIR WORK_DIR"""

import json
import os
import shutil
import socket
import sys

from surface import Ocellus, TOKEN, fail, wait_for

AUTH = {"Authorization": "Bearer " + TOKEN, "Content-Type": "application/json"}


def free_udp_port():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def post(o, path, body, headers=AUTH):
    code, _, reply = o.get(path, headers, "POST", json.dumps(body) if body is not None else "")
    return code, json.loads(reply) if reply else {}


def results(o):
    return o.json("/api/results")["results"]


def main():
    binary, source, work = sys.argv[1:4]
    shutil.rmtree(work, ignore_errors=True)
    # Joints the test does not use are left out: homing them at start costs seconds in a sanitizer build.
    unused = ("neck_swing:off; right_pan:off; right_tilt:off; baseline:off; left_oca:off; right_oca:off; "
              "left_zoom:off; left_focus:off; left_iris:off; right_zoom:off; right_focus:off; right_iris:off")
    toml = f'[general]\nmode = "head"\n[head]\nudp_port = {free_udp_port()}\njoints = "{unused}"\n'
    o = Ocellus(binary, source, os.path.join(work, "running"), toml)
    try:
        status = o.json("/api/status")
        if status["mode"] != "head":
            fail(f"mode is {status['mode']}")
        names = [a["name"] for a in status["actions"]]
        for name in ("head/home", "head/move", "head/reset"):
            if name not in names:
                fail(f"no {name} among the actions {names}")
        wait_for("a tracked frame", lambda: results(o)["frame_index"] >= 0)
        r = results(o)
        for key in ("command", "tracker", "gaze_target", "joints", "homed", "tripped", "camera"):
            if key not in r:
                fail(f"/api/results has no {key}: {r}")
        if len(r["tracker"]["box_px"]) != 4 or not r["homed"] or "left_pan" not in r["joints"]:
            fail(f"odd head results {r}")

        code, _ = post(o, "/api/head/move", {"targets": {"left_pan": 10}}, {})
        if code != 401:
            fail(f"move without the token: {code}")
        for body, field in (({"targets": {"nose": 1}}, "nose"), ({"targets": {"left_pan": "x"}}, "wants a number"),
                            ({"targets": {"left_pan": 400}}, "outside"), ({"nothing": 1}, "targets"),
                            (None, "targets")):
            code, reply = post(o, "/api/head/move", body)
            if code != 400 or field not in reply.get("error", ""):
                fail(f"move {body}: {code} {reply}")
        code, reply = post(o, "/api/head/home", {"axis": "nose"})
        if code != 400 or "axis" not in reply.get("error", ""):
            fail(f"home of an unknown joint: {code} {reply}")

        code, reply = post(o, "/api/head/move", {"targets": {"left_pan": 12.5, "left_tilt": -4}})
        if code != 202 or "move" not in reply.get("queued", {}):
            fail(f"move: {code} {reply}")
        wait_for("left_pan at 12.5 deg", lambda: abs(results(o)["joints"]["left_pan"] - 12.5) < 0.05)
        wait_for("left_tilt at -4 deg", lambda: abs(results(o)["joints"]["left_tilt"] + 4) < 0.05)
        if "OK" not in results(o)["last_command_reply"]:
            fail(f"the move's reply: {results(o)['last_command_reply']}")

        moved_reply = results(o)["last_command_reply"]
        code, reply = post(o, "/api/head/home", {"axis": "left_pan"})
        if code != 202 or reply.get("queued", {}).get("home") != "left_pan":
            fail(f"home left_pan: {code} {reply}")
        wait_for("the home executed", lambda: results(o)["last_command_reply"] != moved_reply)
        if "OK" not in results(o)["last_command_reply"]:
            fail(f"the home's reply: {results(o)['last_command_reply']}")
        wait_for("left_pan homed again", lambda: results(o)["homed"], timeout=60)

        # Clear faults: nothing is faulted, so the reset is carried out at once.
        code, reply = post(o, "/api/head/reset", {"now": 1})
        if code != 400:
            fail(f"reset with a body: {code} {reply}")
        homed_reply = results(o)["last_command_reply"]
        code, reply = post(o, "/api/head/reset", {})
        if code != 202 or reply.get("queued", {}).get("reset") != "all":
            fail(f"reset: {code} {reply}")
        wait_for("the reset executed", lambda: results(o)["last_command_reply"] != homed_reply)
        if "OK" not in results(o)["last_command_reply"]:
            fail(f"the reset's reply: {results(o)['last_command_reply']}")
        code, _, _ = o.get("/snapshot.jpg")
        if code != 200:
            fail(f"/snapshot.jpg answered {code}")
    finally:
        o.check_clean_exit()
    print("head operator surface: results, home and move checked")


if __name__ == "__main__":
    main()
