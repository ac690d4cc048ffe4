#!/bin/sh
# ocellus-eval slam end to end: a short simulated run rendered as an ASL recording with its TUM ground
# truth, evaluated through the image front end; the simulated-feature run on the same world; every
# method and key present, a plot written, bad input refused.
set -eu
eval="$1"
world="$2"
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
"$eval" slam --sim "$world" --write-asl "$dir/rec"
test -f "$dir/rec/cam0/sensor.yaml" && test -f "$dir/rec/odometry.csv" && test -f "$dir/rec/gt.tum"
"$eval" slam --input "$dir/rec" --gt "$dir/rec/gt.tum" --json "$dir/asl.json"
"$eval" slam --sim "$world" --json "$dir/sim.json"
for f in "$dir/asl.json" "$dir/sim.json"; do
    for m in odometry slam3d_batch slam3d slam3d_loop; do
        grep -q "\"$m\"" "$f" || { echo "$f: no method $m"; exit 1; }
    done
    for k in ate_rmse_m final_err_m nees_in_bound loop_closures update_ms_p50; do
        grep -q "\"$k\"" "$f" || { echo "$f: no key $k"; exit 1; }
    done
done
test -s "$dir/asl.png" && test -s "$dir/sim.png"
if "$eval" slam --input "$dir/rec" --gt "$dir/missing.tum" --json "$dir/x.json" 2>"$dir/err"; then
    echo "a missing ground truth was accepted"; exit 1
fi
grep -q "missing.tum" "$dir/err"
for bad in "--max-landmarks 12x" "--max-landmarks 0" "--recycle-after -1"; do
    # shellcheck disable=SC2086 # the flag and its value are two words
    if "$eval" slam --sim "$world" $bad --json "$dir/x.json" 2>"$dir/err"; then
        echo "$bad was accepted"; exit 1
    fi
    grep -q -- "${bad%% *} wants" "$dir/err" || { echo "$bad: no message naming the flag"; cat "$dir/err"; exit 1; }
done
echo ok
