#!/usr/bin/env python3
"""Host check of vm_drm_bochs: the QEMU screendump equals the test pattern, pixel for pixel.

    compare_screendump.py SCREEN.ppm CONSOLE.log TEST_DRM_BOCHS

Reads the screendump (binary PPM), checks that the guest announced the same mode
("OCELLUS-DRM-SHOWN WxH" on the console), makes the expected image for that mode on the host with
`TEST_DRM_BOCHS --pattern-only WxH --expect FILE` and compares the pixels. Exits 0 on a match, 1
otherwise, printing the mode, the number of differing pixels and the first difference.
"""

import os
import re
import subprocess
import sys


def read_ppm(path):
    """(width, height, RGB bytes) of a binary PPM (P6, maxval 255)."""
    data = open(path, "rb").read()
    tokens = []
    pos = 0
    while len(tokens) < 4:
        while data[pos:pos + 1].isspace():
            pos += 1
        if data[pos:pos + 1] == b"#":
            pos = data.index(b"\n", pos) + 1
            continue
        end = pos
        while not data[end:end + 1].isspace():
            end += 1
        tokens.append(data[pos:end])
        pos = end
    pos += 1  # the single whitespace after maxval
    if tokens[0] != b"P6" or tokens[3] != b"255":
        raise ValueError(f"{path}: not a P6 PPM with maxval 255 ({tokens[0]!r}, maxval {tokens[3]!r})")
    width, height = int(tokens[1]), int(tokens[2])
    pixels = data[pos:]
    if len(pixels) != width * height * 3:
        raise ValueError(f"{path}: {len(pixels)} pixel bytes for {width}x{height}, want {width * height * 3}")
    return width, height, pixels


def main():
    if len(sys.argv) != 4:
        print(__doc__.strip().split("\n\n")[1], file=sys.stderr)
        return 2
    screen, console, tool = sys.argv[1:]
    if not os.path.exists(screen):
        print(f"FAIL: no screendump {screen} (the monitor command did not run or failed)")
        return 1
    try:
        width, height, got = read_ppm(screen)
    except (ValueError, IndexError) as e:
        print(f"FAIL: {e}")
        return 1
    shown = re.findall(r"^OCELLUS-DRM-SHOWN (\d+)x(\d+)", open(console, errors="replace").read(), re.M)
    if [(str(width), str(height))] != shown:
        print(f"FAIL: screendump is {width}x{height}, the guest announced {shown}")
        return 1
    expected_path = os.path.join(os.path.dirname(screen), "expected.ppm")
    subprocess.run([tool, "--pattern-only", f"{width}x{height}", "--expect", expected_path], check=True)
    _, _, want = read_ppm(expected_path)
    differing = sum(1 for i in range(0, len(got), 3) if got[i:i + 3] != want[i:i + 3]) if got != want else 0
    print(f"screendump {width}x{height}: {differing} of {width * height} pixels differ from the test pattern")
    if differing:
        first = next(i for i in range(0, len(got), 3) if got[i:i + 3] != want[i:i + 3]) // 3
        print(f"FAIL: first difference at x={first % width} y={first // width}: "
              f"got {tuple(got[first * 3:first * 3 + 3])}, want {tuple(want[first * 3:first * 3 + 3])}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
