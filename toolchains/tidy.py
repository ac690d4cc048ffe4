#!/usr/bin/env python3
"""clang-tidy over the project's translation units, as a test: any finding fails.

    toolchains/tidy.py BUILD_DIR [FILE ...]

Reads BUILD_DIR/compile_commands.json and checks every translation unit under algorithms/, drivers/
and app/ (or only the FILEs given) with the checks in .clang-tidy. Findings in the project's
headers are reported through the units that include them.

A unit's result is cached under $OCELLUS_CACHE/tidy, keyed by its preprocessed text (so a change to
any header it includes runs it again), the compile flags, .clang-tidy and the clang-tidy version.
Only clean results are cached: a unit with findings is checked again on every run.
"""

import concurrent.futures
import hashlib
import json
import os
import shlex
import subprocess
import sys

ROOTS = ("algorithms/", "drivers/", "app/")
TIDY = os.environ.get("CLANG_TIDY", "clang-tidy")


def preprocess_key(entry, source_dir, salt):
    """A hash of what clang-tidy will see for this unit, or None when preprocessing fails."""
    args = shlex.split(entry["command"]) if "command" in entry else list(entry["arguments"])
    out = []
    skip = False
    for a in args:
        if skip:
            skip = False
            continue
        if a == "-o":
            skip = True
            continue
        if a in ("-c", "-MD", "-MMD"):
            continue
        if a in ("-MF", "-MT", "-MQ"):
            skip = True
            continue
        out.append(a)
    # ccache as compiler launcher: preprocess with the compiler itself.
    if os.path.basename(out[0]) == "ccache":
        out = out[1:]
    proc = subprocess.run(out + ["-E", "-P"], cwd=entry["directory"], capture_output=True)
    if proc.returncode != 0:
        return None
    h = hashlib.sha256(salt)
    h.update(" ".join(out).replace(source_dir, "<src>").encode())
    h.update(proc.stdout)
    return h.hexdigest()


def check(entry, source_dir, build_dir, cache_dir, salt):
    rel = os.path.relpath(entry["file"], source_dir)
    key = preprocess_key(entry, source_dir, salt)
    stamp = os.path.join(cache_dir, key) if key else None
    if stamp and os.path.exists(stamp):
        return rel, True, True, ""
    proc = subprocess.run([TIDY, "-p", build_dir, "--quiet", entry["file"]], cwd=source_dir,
                          capture_output=True, text=True)
    findings = [line for line in proc.stdout.splitlines() if ": warning: " in line or ": error: " in line]
    ok = proc.returncode == 0 and not findings
    if ok and stamp:
        with open(stamp, "w", encoding="utf-8") as f:
            f.write(rel + "\n")
    report = proc.stdout if proc.stdout.strip() else proc.stderr
    return rel, ok, False, report


def main():
    if len(sys.argv) < 2:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    source_dir = os.path.realpath(os.path.join(os.path.dirname(__file__), ".."))
    build_dir = os.path.realpath(sys.argv[1])
    db_path = os.path.join(build_dir, "compile_commands.json")
    try:
        with open(db_path, encoding="utf-8") as f:
            db = json.load(f)
    except (OSError, ValueError) as e:
        print(f"tidy: cannot read {db_path}: {e}", file=sys.stderr)
        return 2
    only = {os.path.realpath(p) for p in sys.argv[2:]}
    units = []
    seen = set()
    for entry in db:
        path = os.path.realpath(os.path.join(entry["directory"], entry["file"]))
        rel = os.path.relpath(path, source_dir)
        if not rel.startswith(ROOTS) or path in seen or (only and path not in only):
            continue
        seen.add(path)
        entry = dict(entry, file=path)
        units.append(entry)
    if only and len(units) != len(only):
        missing = sorted(only - seen)
        print(f"tidy: not in {db_path}: {' '.join(missing)}", file=sys.stderr)
        return 2

    cache_dir = os.path.join(os.environ.get("OCELLUS_CACHE", "/var/cache/ocellus"), "tidy")
    os.makedirs(cache_dir, exist_ok=True)
    version = subprocess.run([TIDY, "--version"], capture_output=True, text=True).stdout
    with open(os.path.join(source_dir, ".clang-tidy"), "rb") as f:
        salt = f.read() + version.encode()

    jobs = int(os.environ.get("OCELLUS_TIDY_JOBS", os.cpu_count() or 2))
    failed = []
    cached = 0
    with concurrent.futures.ThreadPoolExecutor(max_workers=jobs) as pool:
        futures = [pool.submit(check, e, source_dir, build_dir, cache_dir, salt) for e in units]
        for fut in concurrent.futures.as_completed(futures):
            rel, ok, hit, report = fut.result()
            cached += hit
            if not ok:
                failed.append(rel)
                print(f"--- {rel}\n{report}", flush=True)
    print(f"tidy: {len(units)} units, {cached} unchanged since a clean check, {len(failed)} with findings")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
