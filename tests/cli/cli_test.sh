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
*)
    fail "unknown case $case_name"
    ;;
esac
echo "PASS: $case_name"
