"""The JSON API, the MJPEG stream and recording on request, end to end:
usage: api_test.py OCELLUS SOURCE_DIR WORK_DIR"""

import json
import os
import shutil
import socket
import sys
import time

from surface import TOKEN, Ocellus, fail


def read_mjpeg_parts(host, port, parts, timeout=15):
    """Reads `parts` JPEG parts of /stream.mjpg and checks the multipart framing (RFC 2046: each part
    is preceded by the boundary delimiter)."""
    s = socket.create_connection((host, port), timeout=timeout)
    s.sendall(b"GET /stream.mjpg?camera=0 HTTP/1.1\r\nHost: x\r\n\r\n")
    buf = b""
    while b"\r\n\r\n" not in buf:
        buf += s.recv(65536)
    head, buf = buf.split(b"\r\n\r\n", 1)
    head = head.decode()
    if " 200 " not in head.splitlines()[0]:
        fail("stream answered " + head.splitlines()[0])
    ctype = [l for l in head.splitlines() if l.lower().startswith("content-type:")][0]
    boundary = ctype.split("boundary=")[1].strip()
    images = []
    while len(images) < parts:
        while b"\r\n\r\n" not in buf:
            buf += s.recv(65536)
        part_head, buf = buf.split(b"\r\n\r\n", 1)
        lines = part_head.decode().split("\r\n")
        if lines[0] != "--" + boundary:
            fail(f"part does not start with the boundary: {lines[0]!r}")
        length = int([l for l in lines if l.lower().startswith("content-length:")][0].split(":")[1])
        while len(buf) < length + 2:
            buf += s.recv(65536)
        jpeg, buf = buf[:length], buf[length:]
        if not jpeg.startswith(b"\xff\xd8") or not jpeg.endswith(b"\xff\xd9"):
            fail("a part is not a complete JPEG")
        if buf[:2] != b"\r\n":
            fail("a part is not followed by CRLF")
        buf = buf[2:]
        images.append(jpeg)
    s.close()
    return images


def main():
    binary, source, work = sys.argv[1:4]
    shutil.rmtree(work, ignore_errors=True)
    o = Ocellus(binary, source, work)
    try:
        status = o.json("/api/status")
        for key in ("mode", "fps", "frames", "counters", "stages", "preview", "recording", "log", "camera"):
            if key not in status:
                fail(f"/api/status has no {key}")
        if status["mode"] != "monitor" or status["camera"]["width"] != 640:
            fail(f"unexpected status {status['mode']} {status['camera']}")
        results = o.json("/api/results")
        if results["mode"] != "monitor" or "mean_level" not in results["results"]:
            fail(f"unexpected results {results}")
        t0 = time.monotonic()
        images = read_mjpeg_parts(o.host, o.port, 10)
        elapsed = time.monotonic() - t0
        if len(set(images)) < 5:
            fail("the stream repeats the same image")
        # 10 images at stream_fps = 10 take about a second; much less means no rate limit.
        if elapsed < 0.6:
            fail(f"10 stream images in {elapsed:.2f} s: the stream is not rate-limited")
        status2 = o.json("/api/status")
        if status2["frames"]["processed"] <= status["frames"]["processed"]:
            fail("frames_processed did not advance")

        auth = {"Authorization": "Bearer " + TOKEN, "Content-Type": "application/json"}
        code, _, body = o.get("/api/record/start", auth, "POST", json.dumps({"name": "api-rec"}))
        if code != 200:
            fail(f"record/start: {code} {body!r}")
        code, _, body = o.get("/api/record/start", auth, "POST", "")
        if code != 409:
            fail(f"a second record/start answered {code}, want 409")
        time.sleep(2.0)
        # Stopping waits for the frames already queued to be written (PNG in a sanitizer build).
        code, _, body = o.get("/api/record/stop", auth, "POST", "", timeout=60)
        if code != 200:
            fail(f"record/stop: {code} {body!r}")
        stopped = json.loads(body)
        index = os.path.join(work, "recordings", "api-rec", "cam0", "data.csv")
        with open(index) as f:
            rows = [l for l in f if not l.startswith("#")]
        pngs = os.listdir(os.path.join(work, "recordings", "api-rec", "cam0", "data"))
        # PNG encoding is slower than 30 fps in a sanitizer build: frames it cannot keep up with are
        # dropped and counted, but every processed frame is either written or counted.
        seen = stopped["frames_written"] + stopped["dropped"]
        if len(rows) < 3 or len(rows) != stopped["frames_written"] or len(pngs) != len(rows) or seen < 30:
            fail(f"recording has {len(rows)} index rows, {len(pngs)} images, API said {stopped}")
        code, _, _ = o.get("/api/record/stop", auth, "POST", "")
        if code != 409:
            fail(f"record/stop without a recording answered {code}, want 409")
        if o.metric("ocellus_recording_frames_written_total") != len(rows):
            fail("ocellus_recording_frames_written_total does not match the recording")
        print(f"stream: 10 parts in {elapsed:.2f} s; recorded {len(rows)} frames in 2 s, "
              f"{stopped['dropped']} dropped")
    finally:
        o.check_clean_exit()
    print("ok")


if __name__ == "__main__":
    main()
