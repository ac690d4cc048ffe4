#!/bin/sh
# ocellus-eval stereo --plot end to end on Middlebury Aloe (opencv-doc) at 160x120: the JSON has the
# scores, and the ground truth, disparity and error pictures are PNG images of the evaluated size.
set -eu
eval_bin="$1"
if [ ! -f /usr/share/doc/opencv-doc/examples/data/aloeL.jpg ]; then
    echo "opencv-doc is not installed"; exit 77
fi
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
"$eval_bin" stereo --size 160x120 --only ocellus_wta --repeat 1 --plot "$dir/plots" --json "$dir/out.json" 2>/dev/null
python3 - "$dir/out.json" "$dir/plots" <<'PY'
import json, os, struct, sys
doc = json.load(open(sys.argv[1]))
m = doc["methods"]["ocellus_wta"]
assert 0 < m["bad2_all"] < 60, m
for name in ("stereo_160x120_gt.png", "stereo_160x120_ocellus_wta_disparity.png", "stereo_160x120_ocellus_wta_error.png"):
    with open(os.path.join(sys.argv[2], name), "rb") as f:
        head = f.read(24)
    assert head[:8] == b"\x89PNG\r\n\x1a\n", name
    assert struct.unpack(">II", head[16:24]) == (160, 120), name
PY
if "$eval_bin" stereo --size 160x120 --only ocellus_wta --repeat 1 --plot /proc/none --json "$dir/x.json" 2> "$dir/err.txt"; then
    echo "an unwritable plot folder was accepted"; exit 1
fi
grep -q -- "--plot" "$dir/err.txt"
echo ok
