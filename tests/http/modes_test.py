"""The operator surface of the sar, panorama, slam and mot modes, end to end: each mode runs on its bundled
input with the server on; /api/results carries the mode's own results (sar: tracking, features, corners
and pose; panorama: the mosaic, and POST /api/panorama/capture blends a frame into it; slam: pose, its
sigma, landmarks and the grid; mot: tracks with ids and boxes, detections),
/api/status names the mode and its stages, and every camera's snapshot is a JPEG (slam's right view is
the map's top view).
usage: modes_test.py OCELLUS SOURCE_DIR WORK_DIR"""

import os
import sys

from surface import TOKEN, Ocellus, fail, wait_for

VTEST = "/usr/share/doc/opencv-doc/examples/data/vtest.avi"


def results(o):
    return o.json("/api/results")["results"]


def check_snapshots(o, cameras):
    for camera in range(cameras):
        code, headers, body = o.get(f"/snapshot.jpg?camera={camera}")
        if code != 200 or headers.get("Content-Type") != "image/jpeg" or not body.startswith(b"\xff\xd8"):
            fail(f"/snapshot.jpg?camera={camera}: {code} {headers.get('Content-Type')}")


def check_sar(o):
    wait_for("a tracked frame with a pose", lambda: results(o).get("pose"), timeout=60)
    r = results(o)
    for key in ("tracking", "pose_ok", "projector_on", "features", "outliers", "threshold_px", "corners_px",
                "counters"):
        if key not in r:
            fail(f"sar /api/results has no {key}: {r}")
    if len(r["corners_px"]) != 4 or r["features"] <= 0 or len(r["pose"]["t_m"]) != 3:
        fail(f"odd sar results {r}")
    if not 0.2 < r["pose"]["t_m"][2] < 3.0:
        fail(f"the object is {r['pose']['t_m'][2]} m away, not about 0.8 m")
    check_snapshots(o, 1)


def check_panorama(o):
    wait_for("the mosaic tracked", lambda: results(o)["tracking"], timeout=60)
    r = results(o)
    for key in ("tracking", "features", "mosaic", "counters", "outline_px"):
        if key not in r:
            fail(f"panorama /api/results has no {key}: {r}")
    code, _, _ = o.get("/api/panorama/capture", method="POST", body="{}")
    if code != 401:
        fail(f"POST /api/panorama/capture without the token answered {code}, not 401")
    auth = {"Authorization": "Bearer " + TOKEN, "Content-Type": "application/json"}
    before = r["counters"]["captures_requested"]
    # Captures are refused while the mosaic is lost (the looping recording jumps back): ask until one
    # is blended.
    def blended():
        if results(o)["tracking"]:
            code, _, body = o.get("/api/panorama/capture", headers=auth, method="POST", body="{}")
            if code != 202:
                fail(f"POST /api/panorama/capture answered {code} {body[:200]!r}")
        return results(o)["mosaic"]["frames"] >= 2
    wait_for("a frame blended by POST /api/panorama/capture", blended, timeout=60)
    r = results(o)
    if r["counters"]["captures_requested"] <= before or r["mosaic"]["width"] <= 320:
        fail(f"odd panorama results after a capture {r}")
    code, _, body = o.get("/api/panorama/reset", headers=auth, method="POST", body="{}")
    if code != 202:
        fail(f"POST /api/panorama/reset answered {code} {body[:200]!r}")
    wait_for("a new mosaic after the reset", lambda: results(o)["counters"]["resets"] == 1 and
             results(o)["mosaic"]["frames"] == 1, timeout=30)
    check_snapshots(o, 1)


def check_slam(o):
    wait_for("landmarks in the map", lambda: results(o)["landmarks"] > 0, timeout=60)
    r = results(o)
    for key in ("pose", "pose_sigma", "features", "used", "landmarks", "loop_closures", "landmarks_xy_m", "grid"):
        if key not in r:
            fail(f"slam /api/results has no {key}: {r}")
    if len(r["landmarks_xy_m"]) != r["landmarks"] or r["grid"]["width_cells"] <= 0:
        fail(f"odd slam results {r}")
    wait_for("free cells in the grid", lambda: results(o)["grid"]["free_cells"] > 0)
    check_snapshots(o, 2)


def check_mot(o):
    wait_for("tracks", lambda: results(o)["tracks"], timeout=60)
    r = results(o)
    for key in ("tracks", "detections_px", "identities"):
        if key not in r:
            fail(f"mot /api/results has no {key}: {r}")
    t = r["tracks"][0]
    if t["id"] < 1 or len(t["box_px"]) != 4 or t["box_px"][3] <= 0 or r["identities"] < t["id"]:
        fail(f"odd mot track {t}")
    check_snapshots(o, 1)


def main():
    binary, source_dir, work_dir = sys.argv[1:4]
    rec = f"{source_dir}/tests/data/recordings"
    cases = [
        ("sar", "sar", "",
         f'[general]\nmode = "sar"\n[sar]\nobject = "{rec}/sar/object.png"\nobject_width_m = 0.3\n'
         f'[display]\nbackend = "file"\nfile = "{work_dir}/sar/projector.png"\n', check_sar),
        ("panorama", "panorama", "",
         f'[general]\nmode = "panorama"\n[panorama]\noutput = "{work_dir}/panorama/mosaic.png"\n'
         f'[display]\nbackend = "none"\n', check_panorama),
        ("slam", "slam", "", '[general]\nmode = "slam"\n[slam]\noutput_dir = ""\n', check_slam),
    ]
    if os.path.exists(VTEST):
        cases.append(("mot", VTEST, 'format = "BGR3"\n',
                      '[general]\nmode = "mot"\n[mot]\nparticles = 30\ndetect_every = 3\n', check_mot))
    else:
        print("opencv-doc is not installed: mot not checked")
    for mode, recording, camera_toml, toml, check in cases:
        o = Ocellus(binary, source_dir, os.path.join(work_dir, mode), extra_toml=toml, recording=recording,
                    camera_toml=camera_toml)
        try:
            status = o.json("/api/status")
            if status["mode"] != mode:
                fail(f"mode is {status['mode']}, not {mode}")
            check(o)
            wait_for(f"{mode}'s stages on the status", lambda: o.json("/api/status")["stages"])
        finally:
            o.check_clean_exit()
        print(f"{mode} operator surface: results and snapshots checked")


if __name__ == "__main__":
    main()
