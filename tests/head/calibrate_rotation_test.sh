#!/bin/sh
# `ocellus calibrate rotation` on the simulated head, the camera replaced by views rendered at the
# schedule's orientations (tests/head/rotation_views.cpp): the intrinsics within the issue's goals
# (focal 0.5 %, principal point 2 px), a 5 mm axis offset flagged (exit 1, nothing written; --force
# writes), and the refusals: no head, too few views, unknown target; `calibrate oca`'s refusals (its
# search runs in process in test_head_oca, where the camera follows the lens).
set -eu
ocellus="$1"
views="$2"
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT

set +e
"$views" render "$dir/pure"
rc=$?
set -e
if [ $rc -eq 77 ]; then
    echo "skipped: opencv-doc textures are not installed"; exit 77
fi
[ $rc -eq 0 ]
"$views" render "$dir/offset" 10 10 3 3 5

# The joints the calibration does not use are left out (homing them costs most of the run).
unused='joints = "neck_swing:off; right_pan:off; right_tilt:off; baseline:off; left_oca:off; right_oca:off; left_zoom:off; left_focus:off; left_iris:off; right_zoom:off; right_focus:off; right_iris:off"'
config() { # NAME INPUT MODE [extra head keys...]
    name="$1"; input="$2"; mode="$3"; shift 3
    { printf '[general]\nmode = "%s"\n[camera]\nbackend = "replay"\ninput = "%s"\n[head]\n' "$mode" "$input"
      for kv in "$@"; do printf '%s\n' "$kv"; done; } > "$dir/$name.toml"
}

# Pure rotation: the calibration meets the goals, both files are written.
config pure "$dir/pure" head "$unused" "calib_output = \"$dir/from_config.yml\""
"$ocellus" -q calibrate rotation --config "$dir/pure.toml" --output "$dir/K.yml" --ros-camera-info "$dir/ros.yaml" \
    > "$dir/out.txt"
cat "$dir/out.txt"
grep -q "parallax: none" "$dir/out.txt"
"$views" check "$dir/pure/K_true.yml" "$dir/K.yml" 0.5 2.0
grep -q "camera_matrix:" "$dir/ros.yaml"
grep -q "distortion_model: plumb_bob" "$dir/ros.yaml"
[ ! -e "$dir/from_config.yml" ] # --output wins over head.calib_output

# The right eye, the left one switched off: its own joints and kinematics, the same views (a single
# camera is the calibrated eye's), camera_info named for it.
unused_left='joints = "neck_swing:off; left_pan:off; left_tilt:off; baseline:off; left_oca:off; right_oca:off; left_zoom:off; left_focus:off; left_iris:off; right_zoom:off; right_focus:off; right_iris:off"'
config right "$dir/pure" head "$unused_left"
"$ocellus" -q calibrate rotation --config "$dir/right.toml" --eye right --output "$dir/R.yml" \
    --ros-camera-info "$dir/ros_right.yaml" > "$dir/out.txt"
cat "$dir/out.txt"
grep -q "parallax: none" "$dir/out.txt"
"$views" check "$dir/pure/K_true.yml" "$dir/R.yml" 0.5 2.0
grep -q "camera_name: right_eye" "$dir/ros_right.yaml"
# A stereo camera: the right eye's views are its second stream; the first stream shows one still view, which
# cannot be calibrated from, so only the right stream can give the result.
mkdir -p "$dir/stereo/cam0/data"
cp -r "$dir/pure/cam0" "$dir/stereo/cam1"
cp "$dir/pure/cam0/data.csv" "$dir/stereo/cam0/data.csv"
still=$(ls "$dir/pure/cam0/data" | head -n 1)
for f in "$dir"/pure/cam0/data/*.png; do cp "$dir/pure/cam0/data/$still" "$dir/stereo/cam0/data/$(basename "$f")"; done
config stereo "$dir/stereo" head "$unused_left"
"$ocellus" -q calibrate rotation --config "$dir/stereo.toml" --eye right --output "$dir/RS.yml" > "$dir/out.txt"
"$views" check "$dir/pure/K_true.yml" "$dir/RS.yml" 0.5 2.0

# A 5 mm offset of the rotation axis (9 views, +-10 degrees): flagged, exit 1, nothing written unless forced.
config offset "$dir/offset" head "$unused" "calib_pan_views = 3" "calib_tilt_views = 3" "calib_pan_deg = 10" "calib_tilt_deg = 10" "calib_output = \"$dir/off.yml\""
if "$ocellus" -q calibrate rotation --config "$dir/offset.toml" > "$dir/out.txt" 2> "$dir/err.txt"; then
    echo "parallax not flagged"; cat "$dir/out.txt"; exit 1
fi
cat "$dir/out.txt"
grep -q "parallax: FLAGGED" "$dir/out.txt"
grep -q "nothing written" "$dir/err.txt"
[ ! -e "$dir/off.yml" ]
"$ocellus" -q calibrate rotation --config "$dir/offset.toml" --force > "$dir/out.txt"
grep -q "calibration written to $dir/off.yml" "$dir/out.txt"
[ -s "$dir/off.yml" ]

expect_fail() { # RC PATTERN ARGS...
    want="$1"; pattern="$2"; shift 2
    set +e
    "$ocellus" -q "$@" > /dev/null 2> "$dir/err.txt"
    rc=$?
    set -e
    if [ $rc -ne "$want" ] || ! grep -q "$pattern" "$dir/err.txt"; then
        echo "ocellus $*: exit $rc, wanted $want and '$pattern':"; cat "$dir/err.txt"; exit 1
    fi
}
# Too few views: 12 scheduled, the recording has 9.
config few "$dir/offset" head "$unused" "calib_pan_views = 4" "calib_tilt_views = 3" "calib_pan_deg = 10" "calib_tilt_deg = 10"
expect_fail 1 "view 9: too few views" calibrate rotation --config "$dir/few.toml"
config nohead "$dir/pure" monitor
expect_fail 1 "no head is configured" calibrate rotation --config "$dir/nohead.toml"
config noeye "$dir/pure" head 'joints = "left_tilt:off"'
expect_fail 1 "has no left_tilt joint" calibrate rotation --config "$dir/noeye.toml"
expect_fail 1 "turns the right eye, and this head has no right_pan joint" calibrate rotation --config "$dir/pure.toml" --eye right
expect_fail 2 "want left or right" calibrate rotation --config "$dir/pure.toml" --eye middle
# `calibrate oca`: the lens joint is needed; a replay camera cannot follow the lens, and runs out of views
# at the second lens position.
expect_fail 1 "moves the left eye's lens, and this head has no left_oca joint" calibrate oca --config "$dir/pure.toml"
lens_on='joints = "neck_swing:off; right_pan:off; right_tilt:off; baseline:off; right_oca:off; left_zoom:off; left_focus:off; left_iris:off; right_zoom:off; right_focus:off; right_iris:off"'
config lens "$dir/offset" head "$lens_on" "calib_pan_views = 3" "calib_tilt_views = 3" "calib_pan_deg = 10" "calib_tilt_deg = 10"
expect_fail 1 "lens at 8.000000 mm: view 0: too few views" calibrate oca --config "$dir/lens.toml"
expect_fail 2 "calibrate oca: --eye middle: want left or right" calibrate oca --config "$dir/lens.toml" --eye middle
expect_fail 2 "calibrate oca: --config FILE is required" calibrate oca
expect_fail 2 "unknown target lens" calibrate lens --config "$dir/pure.toml"
expect_fail 2 "a target is required" calibrate
expect_fail 2 "config FILE is required" calibrate rotation
echo ok
