#!/bin/sh
# ocellus-eval mot end to end: a hand-computed identity switch scored from files (and drawn as an
# identity timeline), a malformed result file refused with its file:line, and a few frames of opencv-doc's
# vtest.avi run without ground truth (track counts, identity changes, result files), and a missing video named.
set -eu
eval_bin="$1"
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
printf '1,1,0,10,50,100,1,1,1\n2,1,0,10,50,100,1,1,1\n3,1,0,10,50,100,1,1,1\n4,1,0,10,50,100,1,1,1\n' > "$dir/gt.txt"
printf '1,1,0,10,50,100,-1,-1,-1,-1\n2,1,0,10,50,100,-1\n3,2,0,10,50,100,-1\n4,2,0,10,50,100,-1\n' > "$dir/swap.txt"
"$eval_bin" mot --gt "$dir/gt.txt" --res "$dir/swap.txt" --json "$dir/out.json"
python3 - "$dir/out.json" <<'PY'
import json, sys
doc = json.load(open(sys.argv[1]))
m = doc["methods"]["swap"]
assert doc["task"] == "mot", doc
for k in ["mota", "motp", "idf1", "idp", "idr", "id_switches", "fragmentations", "mt", "pt", "ml"]:
    assert k in m, k
assert m["id_switches"] == 1 and abs(m["mota"] - 0.75) < 1e-9 and abs(m["idf1"] - 0.5) < 1e-9, m
PY
"$eval_bin" mot --gt "$dir/gt.txt" --res "$dir/swap.txt" --name mine --plot "$dir/plots" --json "$dir/named.json"
head -c 8 "$dir/plots/mot_mine.png" | od -An -c | grep -q "P   N   G"
grep -q '"mine"' "$dir/named.json"
printf '1,1,0,10,50,100\n2,1,0\n' > "$dir/bad.txt"
if "$eval_bin" mot --gt "$dir/gt.txt" --res "$dir/bad.txt" --json "$dir/x.json" 2> "$dir/err.txt"; then
    echo "malformed file accepted"; exit 1
fi
grep -q "bad.txt:2: expected at least 6" "$dir/err.txt"
video=/usr/share/doc/opencv-doc/examples/data/vtest.avi
"$eval_bin" mot --video "$video" --frames 8 --res-dir "$dir/res" --json "$dir/video.json"
python3 - "$dir/video.json" "$dir/res" <<'PY'
import json, os, sys
doc = json.load(open(sys.argv[1]))
assert doc["task"] == "mot" and doc["frames"] == 8 and doc["image_size"] == "768x576", doc
assert doc["detector"]["detections_per_frame"] > 0, doc["detector"]
for name in ["ocellus", "bpf_no_meanshift", "sort_like"]:
    m = doc["methods"][name]
    for k in ["tracks", "mean_track_frames", "id_changes", "fps"]:
        assert k in m, (name, k)
    assert m["tracks"] >= 1 and 1 <= m["mean_track_frames"] <= 8 and m["id_changes"] >= 0, (name, m)
    rows = open(os.path.join(sys.argv[2], name + ".txt")).read().splitlines()
    assert rows and all(1 <= int(r.split(",")[0]) <= 8 for r in rows), name
PY
if "$eval_bin" mot --video "$dir/none.avi" --json "$dir/x.json" 2> "$dir/err.txt"; then
    echo "missing video accepted"; exit 1
fi
grep -q "none.avi: cannot open" "$dir/err.txt"
if "$eval_bin" mot --video "$video" --frames 1 --json "$dir/x.json" 2> "$dir/err.txt"; then
    echo "--frames 1 accepted"; exit 1
fi
grep -q "frames wants a whole number" "$dir/err.txt"
echo ok
