#!/bin/sh
# ocellus-eval mot end to end: a hand-computed identity switch scored from files (and drawn as an
# identity timeline), and a malformed result file refused with its file:line.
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
echo ok
