"""The status page in a real browser: Debian's chromium, headless, driven over the DevTools protocol.
Checks that the page loads without console errors, that the preview is not blank and changes over
time, that the counters advance, and saves a screenshot (status_page.png in WORK_DIR).
usage: browser_test.py OCELLUS SOURCE_DIR WORK_DIR"""

import base64
import json
import os
import shutil
import subprocess
import sys
import time
import urllib.request

from cdp import DevTools
from surface import Ocellus, fail, skip

# Pixel statistics of the first preview, drawn into a canvas (same origin, so readable).
PREVIEW_STATS = """(() => {
  const img = document.getElementById('preview0');
  if (!img || img.naturalWidth === 0) return null;
  const c = document.createElement('canvas');
  c.width = img.naturalWidth; c.height = img.naturalHeight;
  const g = c.getContext('2d');
  g.drawImage(img, 0, 0);
  const d = g.getImageData(0, 0, c.width, c.height).data;
  let sum = 0, sq = 0, hash = 0;
  for (let i = 0; i < d.length; i += 4) {
    const v = d[i + 1]; sum += v; sq += v * v; hash = (hash * 31 + v) >>> 0;
  }
  const n = d.length / 4, mean = sum / n;
  return {width: c.width, height: c.height, mean: mean, std: Math.sqrt(sq / n - mean * mean), hash: hash};
})()"""

COUNTER = """(() => {
  for (const row of document.querySelectorAll('#pipeline tr')) {
    if (row.cells[0].textContent === 'frames processed') return Number(row.cells[1].textContent);
  }
  return null;
})()"""


def start_chromium(work):
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if not chromium:
        skip("chromium is not installed")
    profile = os.path.join(work, "chromium-profile")
    shutil.rmtree(profile, ignore_errors=True)
    proc = subprocess.Popen([chromium, "--headless", "--no-sandbox", "--disable-gpu",
                             "--disable-background-networking", "--no-first-run", "--no-default-browser-check",
                             "--disable-extensions", "--mute-audio", f"--user-data-dir={profile}",
                             "--remote-debugging-port=0", "--window-size=1280,1100", "about:blank"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    port_file = os.path.join(profile, "DevToolsActivePort")
    deadline = time.monotonic() + 30
    while not os.path.exists(port_file) or os.path.getsize(port_file) == 0:
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            fail("chromium did not open its DevTools port")
        time.sleep(0.1)
    port = int(open(port_file).read().split()[0])
    with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=10) as r:
        targets = json.load(r)
    page = [t for t in targets if t["type"] == "page"][0]
    return proc, page["webSocketDebuggerUrl"]


def console_errors(events):
    errors = []
    for e in events:
        p = e.get("params", {})
        if e["method"] == "Runtime.exceptionThrown":
            errors.append("exception: " + json.dumps(p.get("exceptionDetails", {}))[:300])
        elif e["method"] == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
            errors.append("console.error: " + json.dumps(p.get("args", []))[:300])
        elif e["method"] == "Log.entryAdded" and p.get("entry", {}).get("level") == "error":
            errors.append("log: " + p["entry"].get("text", "") + " " + p["entry"].get("url", ""))
    return errors


def main():
    binary, source, work = sys.argv[1:4]
    shutil.rmtree(os.path.join(work, "recordings"), ignore_errors=True)
    o = Ocellus(binary, source, work)
    browser = None
    try:
        browser, ws_url = start_chromium(work)
        dt = DevTools(ws_url)
        dt.call("Runtime.enable")
        dt.call("Log.enable")
        dt.call("Page.enable")
        dt.call("Page.navigate", url=o.url("/"))
        dt.wait_event("Page.loadEventFired")

        def wait_for(expression, what, timeout=20):
            deadline = time.monotonic() + timeout
            while time.monotonic() < deadline:
                v = dt.evaluate(expression)
                if v is not None:
                    return v
                time.sleep(0.2)
            fail(f"the page never showed {what}")

        first = wait_for(PREVIEW_STATS, "a preview image")
        count1 = wait_for(COUNTER, "the frame counter")
        time.sleep(2.5)
        second = wait_for(PREVIEW_STATS, "a preview image")
        # The page polls once a second; on a loaded machine a poll can be late, so allow a few.
        deadline = time.monotonic() + 10
        count2 = wait_for(COUNTER, "the frame counter")
        while count2 <= count1 and time.monotonic() < deadline:
            time.sleep(0.5)
            count2 = wait_for(COUNTER, "the frame counter")
        print(f"preview 1: {first}\npreview 2: {second}\nframes processed: {count1} -> {count2}")
        if first["width"] != 640 or first["height"] != 480:
            fail(f"preview is {first['width']}x{first['height']}, want 640x480")
        for stats in (first, second):
            if stats["std"] < 5 or not 10 < stats["mean"] < 245:
                fail(f"the preview looks blank: {stats}")
        if first["hash"] == second["hash"]:
            fail("the preview did not change in 2.5 s")
        if not count2 > count1:
            fail(f"the frame counter did not advance ({count1} -> {count2})")
        mode = dt.evaluate("document.getElementById('mode').textContent")
        if mode != "monitor":
            fail(f"the page shows mode {mode!r}")
        log_text = dt.evaluate("document.getElementById('log').textContent")
        if "operator surface on" not in log_text:
            fail("the recent log lines are not on the page")

        shot = dt.call("Page.captureScreenshot", format="png")
        path = os.path.join(work, "status_page.png")
        with open(path, "wb") as f:
            f.write(base64.b64decode(shot["data"]))
        print(f"screenshot: {path}")

        dt.call("Runtime.evaluate", expression="1")  # collect events that arrived meanwhile
        errors = console_errors(dt.events)
        if errors:
            fail("console errors:\n" + "\n".join(errors))
        dt.ws.close()
    finally:
        if browser is not None:
            browser.terminate()
            try:
                browser.wait(timeout=10)
            except subprocess.TimeoutExpired:
                browser.kill()
        o.check_clean_exit()
    print("ok")


if __name__ == "__main__":
    main()
