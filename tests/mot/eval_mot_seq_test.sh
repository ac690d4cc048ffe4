#!/bin/sh
# ocellus-eval mot on MOTChallenge folders, end to end: --write-seq writes the four panning scenes
# (seqinfo.ini, img1/, gt/gt.txt, det/det.txt), the first 40 frames of one are scored with --seq by
# every method (with and without camera-motion compensation, and per sequence), and broken folders are
# refused with the file and the fault.
set -eu
eval_bin="$1"
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
"$eval_bin" mot --write-seq "$dir/all" 2> "$dir/write.log"
for n in 1 2 3 4; do
    s="$dir/all/ocellus-pan$n"
    test -f "$s/seqinfo.ini" && test -f "$s/gt/gt.txt" && test -f "$s/det/det.txt" && test -f "$s/img1/000300.png"
    grep -q '^seqLength=300$' "$s/seqinfo.ini"
    grep -q '^groundHomography=' "$s/seqinfo.ini"
done
# A 40-frame cut of the first scene.
src="$dir/all/ocellus-pan1"
cut="$dir/pan40"
mkdir -p "$cut/img1" "$cut/gt" "$cut/det"
i=1
while [ $i -le 40 ]; do
    f=$(printf '%06d.png' $i)
    ln -s "$src/img1/$f" "$cut/img1/$f"
    i=$((i + 1))
done
sed 's/^seqLength=300$/seqLength=40/; s/^name=.*/name=pan40/' "$src/seqinfo.ini" > "$cut/seqinfo.ini"
awk -F, '$1 <= 40' "$src/gt/gt.txt" > "$cut/gt/gt.txt"
awk -F, '$1 <= 40' "$src/det/det.txt" > "$cut/det/det.txt"
"$eval_bin" mot --seq "$cut" --per-sequence --json "$dir/out.json" 2> "$dir/eval.log"
python3 - "$dir/out.json" "$cut" <<'PY'
import json, sys
doc = json.load(open(sys.argv[1]))
assert doc["task"] == "mot" and doc["input"] == sys.argv[2], (doc["task"], doc["input"])
names = ["ocellus", "ocellus_hungarian", "bpf_no_meanshift", "sort_like"]
for n in names + [m + "_no_motion_compensation" for m in names if m != "sort_like"]:
    m = doc["methods"][n]
    for k in ["mota", "motp", "idf1", "id_switches", "fragmentations", "mt", "pt", "ml", "fps"]:
        assert k in m, (n, k)
    # Exact ground truth and mildly noisy detections of four walkers: every method tracks them.
    assert m["mota"] > 0.5 and m["idf1"] > 0.6, (n, m)
# --per-sequence: one folder, so its scores are the totals.
seqs = doc["sequences"]
assert list(seqs) == ["pan40"], list(seqs)
for n, m in doc["methods"].items():
    for k in ["mota", "idf1", "id_switches", "false_positives", "false_negatives", "result_tracks"]:
        assert seqs["pan40"][n][k] == m[k], (n, k, seqs["pan40"][n][k], m[k])
PY
# Broken folders.
broken="$dir/broken"
refused() { # the broken folder is refused, with $1 in the error
    if "$eval_bin" mot --seq "$broken" --json "$dir/x.json" 2> "$dir/err.txt"; then
        echo "accepted: $1"; exit 1
    fi
    grep -q "$1" "$dir/err.txt" || { cat "$dir/err.txt"; exit 1; }
}
reset() { rm -rf "$broken"; cp -r "$cut" "$broken"; }
reset; rm "$broken/det/det.txt"; refused "det/det.txt: cannot open"
reset; sed -i '3s/.*/3,-1,1,2/' "$broken/det/det.txt"; refused "det.txt:3: expected at least 6"
reset; sed -i 's/^seqLength=40$/seqLength=forty/' "$broken/seqinfo.ini"; refused 'seqLength = "forty" is not a positive whole number'
reset; sed -i 's/^imWidth=.*/imWidth=640/' "$broken/seqinfo.ini"; refused "but seqinfo.ini says imWidth=640"
reset; rm "$broken/img1/000017.png"; refused "000017.png: cannot read the image"
echo ok
