#!/bin/sh
# End-to-end tests of the ocellus command line: cli_test.sh CASE OCELLUS_BINARY SOURCE_DIR
set -eu
case_name=$1
ocellus=$2
src=$3
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

json_check() {  # json_check FILE PYTHON_EXPRESSION (with the document as d)
    python3 -c "import json,sys; d=json.load(open(sys.argv[1])); assert $2, 'check failed: ' + sys.argv[2]" "$1" "$2"
}

case "$case_name" in
version)
    out=$("$ocellus" version)
    echo "$out"
    echo "$out" | grep -q '^ocellus [0-9]' || fail "no version line"
    echo "$out" | grep -q 'git ' || fail "no git hash"
    ;;
usage)
    set +e
    "$ocellus" frobnicate 2>"$work/err"; rc=$?
    set -e
    [ "$rc" = 2 ] || fail "unknown command gave exit $rc, want 2"
    grep -q 'unknown command frobnicate' "$work/err" || fail "message does not name the command"
    ;;
check_config_ok)
    for f in "$src"/config/*.toml; do
        "$ocellus" check-config "$f" || fail "$f rejected"
    done
    ;;
check_config_unknown_key)
    printf '[general]\nmode = "monitor"\n\n[camera]\nwidht = 640\n' > "$work/bad.toml"
    touch "$work/marker"
    set +e
    "$ocellus" check-config "$work/bad.toml" 2>"$work/err"; rc=$?
    set -e
    cat "$work/err"
    [ "$rc" = 2 ] || fail "exit $rc, want 2"
    grep -q "bad.toml:5:[0-9]*: camera.widht" "$work/err" || fail "message lacks file:line:key"
    [ "$(ls "$work")" = "$(printf 'bad.toml\nerr\nmarker')" ] || fail "check-config left files behind"
    ;;
check_config_bad_value)
    printf '[camera]\nwidth = 0\nbuffers = "four"\n' > "$work/bad.toml"
    set +e
    "$ocellus" run --config "$work/bad.toml" 2>"$work/err"; rc=$?
    set -e
    cat "$work/err"
    [ "$rc" = 2 ] || fail "exit $rc, want 2"
    grep -q "bad.toml:2:[0-9]*: camera.width" "$work/err" || fail "range error lacks file:line:key"
    grep -q "bad.toml:3:[0-9]*: camera.buffers" "$work/err" || fail "type error lacks file:line:key"
    ;;
replay_report)
    "$ocellus" -q replay --config "$src/config/ocellus.toml" --input "$src/tests/data/recordings/default" \
        --report "$work/report.json"
    json_check "$work/report.json" "d['frames_in'] > 0 and d['frames_processed'] == d['frames_in']"
    json_check "$work/report.json" "d['frames_dropped'] == 0"
    json_check "$work/report.json" "all(set(s) == {'p50_ms','p99_ms','count'} for s in d['stages'].values())"
    json_check "$work/report.json" "{'capture','frame','stats','texture'} <= set(d['stages'])"
    json_check "$work/report.json" "len(d['results']['frames']) == d['frames_processed']"
    "$ocellus" -q replay --config "$src/config/ocellus.toml" --input "$src/tests/data/recordings/default" \
        --max-frames 7 --report "$work/short.json"
    json_check "$work/short.json" "d['frames_processed'] == 7"
    ;;
replay_http)
    # The operator surface during a replay: paced, so that the page can be asked while frames flow.
    "$ocellus" replay --config "$src/config/ocellus.toml" --input "$src/tests/data/recordings/default" \
        --realtime --http-port 0 --report "$work/report.json" 2> "$work/log" &
    pid=$!
    python3 - "$work/log" <<'PY' || { kill "$pid" 2>/dev/null; cat "$work/log"; fail "no operator surface during the replay"; }
import json, re, sys, time, urllib.request
deadline = time.monotonic() + 30
while time.monotonic() < deadline:
    m = re.search(r"operator surface on (http://[0-9.]+:[0-9]+)/", open(sys.argv[1]).read())
    if m:
        break
    time.sleep(0.05)
else:
    sys.exit("no 'operator surface on' line")
status = json.load(urllib.request.urlopen(m.group(1) + "/api/status", timeout=5))
assert status["mode"] == "monitor", status
PY
    wait "$pid" || fail "the replay failed"
    json_check "$work/report.json" "d['frames_processed'] == d['frames_in'] and d['frames_in'] > 0"
    set +e
    "$ocellus" replay --config "$src/config/ocellus.toml" --input "$src/tests/data/recordings/default" \
        --http-port 70000 --report "$work/r.json" 2> "$work/err"; rc=$?
    set -e
    [ "$rc" = 2 ] || fail "port 70000: exit $rc, want 2"
    grep -q "ocellus replay: --http-port 70000 is not a TCP port" "$work/err" || fail "port 70000 not named"
    ;;
replay_slam_outputs)
    # The slam mode's files from `ocellus replay`: trajectory (TUM) and covariance per frame, the map with
    # its standard deviations, and the occupancy grid for ROS map_server; an unwritable folder refused.
    sed "s|^output_dir = .*|output_dir = \"$work/out\"|" "$src/config/slam.toml" > "$work/slam.toml"
    "$ocellus" -q replay --config "$work/slam.toml" --input "$src/tests/data/recordings/slam" --report "$work/r.json"
    python3 - "$work/r.json" "$work/out" "$src/tests/data/recordings/slam/gt.tum" <<'PY' || fail "slam outputs"
import json, math, sys
report, out, gt_path = json.load(open(sys.argv[1])), sys.argv[2], sys.argv[3]
n = report["frames_processed"]
rows = lambda name: [l for l in open(f"{out}/{name}") if not l.startswith("#")]
tum = [list(map(float, l.split())) for l in rows("trajectory.tum")]
assert len(tum) == n and all(len(p) == 8 for p in tum), (len(tum), n)
assert all(b[0] > a[0] for a, b in zip(tum, tum[1:])), "timestamps not increasing"
assert tum[0][1:3] == [0.0, 0.0], tum[0]  # the map frame is the start pose
cov = [list(map(float, l.split(","))) for l in rows("covariance.csv")]
assert len(cov) == n and all(c[1] >= 0 and c[4] >= 0 and c[6] >= 0 for c in cov)
landmarks = rows("landmarks.csv")
totals = report["results"]["totals"]
assert len(landmarks) == totals["landmarks"] > 0, (len(landmarks), totals["landmarks"])
assert len(report["results"]["outputs"]) == 5, report["results"]["outputs"]
# Against the ground truth, in the start frame: the error stays well below the 5.6 x 4.4 m room.
gt = {round(float(l.split()[0]), 3): list(map(float, l.split()[1:4])) for l in open(gt_path) if not l.startswith("#")}
t0 = min(gt)
x0, y0 = gt[t0][0], gt[t0][1]
errs = [math.hypot(p[1] - (gt[round(p[0], 3)][0] - x0), p[2] - (gt[round(p[0], 3)][1] - y0)) for p in tum if round(p[0], 3) in gt]
assert len(errs) == n, (len(errs), n)
rmse = math.sqrt(sum(e * e for e in errs) / n)
assert rmse < 0.5, rmse
pgm = open(f"{out}/grid.pgm", "rb").read()
header = pgm.split(b"\n", 3)
assert header[0] == b"P5" and header[2] == b"255", header[:3]
w, h = map(int, header[1].split())
assert len(header[3]) == w * h, (len(header[3]), w, h)
occupied = header[3].count(0)  # map_server: 0 occupied, 254 free, 205 unknown
assert occupied == totals["grid_occupied_cells"] > 0, (occupied, totals["grid_occupied_cells"])
yaml = open(f"{out}/grid.yaml").read()
assert "image: grid.pgm" in yaml and "resolution:" in yaml, yaml
print(f"slam outputs: {n} poses, ATE {rmse:.3f} m, {len(landmarks)} landmarks, grid {w}x{h}")
PY
    sed "s|^output_dir = .*|output_dir = \"/proc/ocellus\"|" "$src/config/slam.toml" > "$work/bad.toml"
    set +e
    "$ocellus" -q replay --config "$work/bad.toml" --input "$src/tests/data/recordings/slam" --report "$work/x.json" \
        2> "$work/err"; rc=$?
    set -e
    [ "$rc" = 2 ] || fail "unwritable output_dir: exit $rc, want 2"
    grep -q "slam.output_dir: cannot" "$work/err" || { cat "$work/err"; fail "unwritable output_dir not named"; }
    ;;
replay_missing_input)
    set +e
    "$ocellus" replay --config "$src/config/ocellus.toml" --input "$work/nowhere" --report "$work/r.json" 2>"$work/err"; rc=$?
    set -e
    cat "$work/err"
    [ "$rc" = 1 ] || fail "exit $rc, want 1"
    grep -q "$work/nowhere" "$work/err" || fail "message does not name the input"
    [ ! -e "$work/r.json" ] || fail "a report was written for a run that never started"
    ;;
record_kill9)
    # Record from the bundled recording at its recorded pace, kill -9 at several moments, and check
    # that every frame named in the index replays with the strict (fail) policy.
    printf '[camera]\nbackend = "replay"\ninput = "%s"\n[replay]\nrealtime = true\nloop = true\n' \
        "$src/tests/data/recordings/default" > "$work/rec.toml"
    printf '[replay]\non_error = "fail"\n' > "$work/strict.toml"
    for delay in 0.15 0.4 0.7 1.1 1.6; do
        out="$work/rec-$delay"
        "$ocellus" -q record --config "$work/rec.toml" --output "$out" &
        pid=$!
        # Start the clock once the recording exists (start-up under the sanitizers is slow).
        tries=0
        while [ ! -f "$out/cam0/data.csv" ] && [ "$tries" -lt 200 ]; do sleep 0.05; tries=$((tries + 1)); done
        sleep "$delay"
        kill -9 "$pid"
        wait "$pid" 2>/dev/null || true
        [ -f "$out/cam0/data.csv" ] || fail "no index after kill -9 at $delay s"
        lines=$(grep -vc '^#' "$out/cam0/data.csv" || true)
        echo "killed at $delay s: $lines frames in the index"
        if [ "$lines" -gt 0 ]; then
            "$ocellus" -q replay --config "$work/strict.toml" --input "$out" --report "$work/r.json" \
                || fail "recording killed at $delay s does not replay"
            json_check "$work/r.json" "d['frames_processed'] == $lines and d['counters']['camera']['skipped'] == 0"
        fi
    done
    ;;
run_default)
    (cd "$work" && "$ocellus" -q run --config "$src/config/ocellus.toml" --report "$work/run.json")
    json_check "$work/run.json" "d['ok'] and d['frames_processed'] > 0 and d['mode'] == 'monitor'"
    ;;
calibrate_projector)
    # The two steps on the rendered projector-camera scene: the patterns, then the captures of 6 poses.
    writer=$4
    "$ocellus" calibrate projector --patterns "$work/patterns" --projector 640x400 > "$work/out"
    cat "$work/out"
    [ "$(ls "$work/patterns" | wc -l)" = 40 ] || fail "not 40 pattern images"
    [ -f "$work/patterns/00.png" ] && [ -f "$work/patterns/39.png" ] || fail "patterns not numbered 00..39"
    truth=$("$writer" "$work/captures")
    "$ocellus" calibrate projector --captures "$work/captures" --projector 640x400 --board 9x6 --square 0.03 \
        --output "$work/projector.yaml" > "$work/out"
    cat "$work/out"
    grep -q '^poses 6: pose_00 54 corners' "$work/out" || fail "summary lacks the poses and corners"
    grep -q '^projector 640x400 .* rms [0-9.]* px' "$work/out" || fail "summary lacks the projector rms"
    python3 - "$work/projector.yaml" $truth <<'PY' || fail "the calibration file does not match the scene"
import re, sys
text = open(sys.argv[1]).read()
fx, fy, cx, cy, tx, ty, tz = map(float, sys.argv[2:])
def matrix(key):
    m = re.search(key + r": !!opencv-matrix\s+rows: (\d+)\s+cols: (\d+)\s+dt: d\s+data: \[([^\]]*)\]", text)
    assert m, key + " missing"
    return [float(v) for v in m.group(3).split(",")]
K = matrix("projector_matrix")
T = matrix("T_proj_from_cam")
assert abs(K[0] / fx - 1) < 0.01 and abs(K[4] / fy - 1) < 0.01, K
assert abs(K[2] - cx) < 4 and abs(K[5] - cy) < 4, K
assert max(abs(T[3] - tx), abs(T[7] - ty), abs(T[11] - tz)) < 0.004, T
for key in ("projector_width: 640", "projector_height: 400", "image_width: 640", "camera_matrix:",
            "distortion_coefficients:", "projector_distortion:"):
    assert key in text, key
PY
    # refused WHAT MESSAGE [OPTION]: the capture step exits 1 with MESSAGE on stderr.
    refused() {
        set +e
        "$ocellus" calibrate projector --captures "$work/captures" --projector 640x400 --board 9x6 --square 0.03 \
            --output "$work/projector.yaml" ${3:-} 2> "$work/err"; rc=$?
        set -e
        cat "$work/err"
        [ "$rc" = 1 ] || fail "$1 gave exit $rc, want 1"
        grep -q "$2" "$work/err" || fail "$1: the message lacks '$2'"
    }
    refused "an existing output without --force" 'projector.yaml: exists (--force to overwrite)'
    for bad in extra unreadable; do
        if [ "$bad" = extra ]; then
            touch "$work/captures/pose_00/notes.txt"; want='pose_00/notes.txt: not a pattern capture'
        else
            rm "$work/captures/pose_00/notes.txt"; cp "$work/captures/pose_00/05.png" "$work/05.png"
            echo garbage > "$work/captures/pose_00/05.png"; want='pose_00/05.png: cannot be read as an image'
        fi
        refused "an $bad capture" "$want" --force
    done
    mv "$work/05.png" "$work/captures/pose_00/05.png"
    rm "$work/captures/pose_02/17.png"
    refused "a missing capture" 'captures/pose_02/17.png: missing' --force
    # The device step, wired to the configured camera and display: the sar example's replayed camera and
    # file display, a 64x40 projector (26 patterns; the 30 recorded frames suffice).
    sed -e "s|^file = .*|file = \"$work/projector.png\"|" -e "s|\.\./tests/|$3/tests/|" "$3/config/sar.toml" > "$work/sar.toml"
    "$ocellus" calibrate projector --config "$work/sar.toml" --capture "$work/device/pose_00" --projector 64x40 \
        --settle-ms 0 > "$work/out"
    cat "$work/out"
    [ "$(ls "$work/device/pose_00" | wc -l)" = 26 ] || fail "the device capture did not write 26 captures"
    grep -q '^26 patterns shown on file and captured from' "$work/out" || fail "device capture summary"
    set +e
    "$ocellus" calibrate projector --config "$work/sar.toml" --capture "$work/device/pose_00" --projector 64x40 \
        2> "$work/err"; rc=$?
    "$ocellus" calibrate projector --capture "$work/device/pose_01" --projector 64x40 2> "$work/err2"; rc2=$?
    set -e
    cat "$work/err" "$work/err2"
    [ "$rc" = 1 ] && grep -q 'pose_00/00.png exists: the pose was captured already' "$work/err" ||
        fail "a captured pose was not refused"
    [ "$rc2" = 2 ] && grep -q -- '--capture needs --config FILE' "$work/err2" || fail "--capture without --config"
    ;;
*)
    fail "unknown case $case_name"
    ;;
esac
echo "PASS: $case_name"
