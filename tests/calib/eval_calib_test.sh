#!/bin/sh
# ocellus-eval calib-chessboard on opencv-doc's left01..14 against the figures of OpenCV's own
# calibration of them, and calib-rotation's refusals of bad input.
set -eu
eval_bin="$1"
data=/usr/share/doc/opencv-doc/examples/data
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
if [ ! -f "$data/left01.jpg" ]; then
    echo "skipped: opencv-doc not installed"; exit 77
fi
"$eval_bin" calib-chessboard --images "$data/left*.jpg" --json "$dir/chess.json"
python3 - "$dir/chess.json" <<'PY'
import json, sys
doc = json.load(open(sys.argv[1]))
assert doc["task"] == "calib-chessboard", doc
for name in ["ocellus", "cv_calibrate_camera"]:
    m = doc["methods"][name]
    assert abs(m["rms_px"] - 0.409) < 0.005 and abs(m["fx"] - 536.07) < 0.1 and abs(m["fy"] - 536.02) < 0.1, m
    assert abs(m["cx"] - 342.37) < 0.1 and abs(m["cy"] - 235.54) < 0.1, m
PY
printf 'view_00.png 1 0 0 0\nview_01.png 1 0 0\n' > "$dir/rot.txt"
if "$eval_bin" calib-rotation --images "$dir" --rotations "$dir/rot.txt" --json "$dir/x.json" 2> "$dir/err.txt"; then
    echo "malformed rotations accepted"; exit 1
fi
grep -q "rot.txt:2: expected" "$dir/err.txt"
if "$eval_bin" calib-rotation --json "$dir/x.json" 2> "$dir/err.txt"; then
    echo "calib-rotation without input accepted"; exit 1
fi
grep -q "images DIR or --synth" "$dir/err.txt"
echo ok
