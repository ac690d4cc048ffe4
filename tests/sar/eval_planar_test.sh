#!/bin/sh
# ocellus-eval planar end to end: short generated sequences written as POT folders, scored from a folder
# with every method's keys present and its corner-error plot, and a malformed groundtruth.txt refused with its line.
set -eu
eval_bin="$1"
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
if [ ! -f /usr/share/doc/opencv-doc/examples/data/graf1.png ]; then
    echo "skipped: opencv-doc textures absent"; exit 77
fi
"$eval_bin" planar --synth --frames 12 --write "$dir/seqs" 2> "$dir/write.log"
seq="$dir/seqs/graf_home"
test -f "$seq/groundtruth.txt" && test -f "$seq/object.png" && test -f "$seq/K.yaml" && test -f "$seq/img/0012.jpg"
test "$(wc -l < "$seq/groundtruth.txt")" -eq 12
"$eval_bin" planar --seq "$seq" --delay 2 --plot "$dir/plots" --json "$dir/out.json" 2> "$dir/eval.log"
python3 - "$dir/out.json" "$dir/plots" <<'PY'
import json, os, struct, sys
doc = json.load(open(sys.argv[1]))
# The corner-error figure: a PNG of 900x360 named after the sequence, listed in the JSON.
png = os.path.join(sys.argv[2], "planar_graf_home.png")
assert doc["plots"] == [png], doc.get("plots")
head = open(png, "rb").read(24)
assert head[:8] == b"\x89PNG\r\n\x1a\n" and struct.unpack(">II", head[16:24]) == (900, 360), head
assert doc["task"] == "planar", doc
names = ["ocellus", "ocellus_intermodes", "ocellus_isodata", "ocellus_moments", "ocellus_percentile",
         "no_filter", "fixed_threshold", "orb_every_frame"]
for n in names:
    m = doc["methods"][n]
    for k in ["corner_rmse_px", "corner_median_px", "corner_p95_px", "failure_rate", "pose_rmse",
              "track_p50_ms", "track_p99_ms", "lk_ms", "threshold_ms", "filter_ms", "pnp_ms", "render_ms"]:
        assert k in m, (n, k)
    assert m["frames"] == 12, m
# ORB on every frame of a clean start finds the object on the first frame.
assert doc["methods"]["orb_every_frame"]["corner_median_px"] < 10, doc["methods"]["orb_every_frame"]
assert "goals" in doc
PY
sed -i '3s/.*/1 2 3/' "$seq/groundtruth.txt"
if "$eval_bin" planar --seq "$seq" --json "$dir/x.json" 2> "$dir/err.txt"; then
    echo "malformed groundtruth accepted"; exit 1
fi
grep -q "groundtruth.txt line 3" "$dir/err.txt"
echo ok
