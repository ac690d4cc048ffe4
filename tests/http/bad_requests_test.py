"""Bad requests get 4xx answers, are counted in /metrics, and nothing crashes:
usage: bad_requests_test.py OCELLUS SOURCE_DIR WORK_DIR"""

import shutil
import socket
import sys

from surface import TOKEN, Ocellus, fail


def raw(o, data, timeout=10):
    """Sends raw bytes, returns the status code of the answer (0 when the server just closed)."""
    s = socket.create_connection((o.host, o.port), timeout=timeout)
    try:
        s.sendall(data)
        answer = b""
        while b"\r\n" not in answer:
            chunk = s.recv(4096)
            if not chunk:
                break
            answer += chunk
    except (ConnectionResetError, BrokenPipeError):
        return 0
    finally:
        s.close()
    if not answer:
        return 0
    return int(answer.split(b" ", 2)[1])


def main():
    binary, source, work = sys.argv[1:4]
    shutil.rmtree(work, ignore_errors=True)
    o = Ocellus(binary, source, work, "max_request_bytes = 8192\n")
    try:
        bad_before = o.metric("ocellus_http_bad_requests_total")
        big = "a" * 20000
        many = "".join(f"X-Filler-{i}: {'b' * 500}\r\n" for i in range(30))
        cases = [
            # (what, request bytes, accepted answers)
            ("unknown camera", b"GET /snapshot.jpg?camera=7 HTTP/1.1\r\nHost: x\r\n\r\n", {404}),
            ("unknown camera on the stream", b"GET /stream.mjpg?camera=2 HTTP/1.1\r\nHost: x\r\n\r\n", {404}),
            ("camera not a number", b"GET /snapshot.jpg?camera=one HTTP/1.1\r\nHost: x\r\n\r\n", {400}),
            ("negative camera", b"GET /snapshot.jpg?camera=-1 HTTP/1.1\r\nHost: x\r\n\r\n", {400}),
            ("bad percent escape", b"GET /snapshot.jpg?camera=%zz%0 HTTP/1.1\r\nHost: x\r\n\r\n", {400}),
            ("two different cameras", b"GET /snapshot.jpg?camera=0&camera=1 HTTP/1.1\r\nHost: x\r\n\r\n", {400}),
            ("unknown parameter", b"GET /metrics?debug=1 HTTP/1.1\r\nHost: x\r\n\r\n", {400}),
            ("bare query garbage", b"GET /api/status?&&=&= HTTP/1.1\r\nHost: x\r\n\r\n", {400}),
            ("latency out of range", b"GET /api/latency?last=999999 HTTP/1.1\r\nHost: x\r\n\r\n", {400}),
            ("no such path", b"GET /etc/passwd HTTP/1.1\r\nHost: x\r\n\r\n", {404}),
            ("path escape", b"GET /../../../../etc/passwd HTTP/1.1\r\nHost: x\r\n\r\n", {400, 404}),
            ("huge header line", f"GET / HTTP/1.1\r\nHost: x\r\nX-Big: {big}\r\n\r\n".encode(), {400, 431}),
            ("headers over max_request_bytes", f"GET / HTTP/1.1\r\nHost: x\r\n{many}\r\n".encode(), {431}),
            ("huge request line", f"GET /?{big} HTTP/1.1\r\nHost: x\r\n\r\n".encode(), {400, 414}),
            ("body over max_request_bytes",
             f"POST /api/record/start HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer {TOKEN}\r\n"
             f"Content-Length: 100000\r\n\r\n".encode() + b"x" * 100000, {413}),
            ("malformed request line", b"HELLO\r\n\r\n", {400}),
            ("control without token", b"POST /api/record/start HTTP/1.1\r\nHost: x\r\nContent-Length: 0\r\n\r\n",
             {401}),
            ("control with a wrong token",
             b"POST /api/record/start HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer wrong\r\n"
             b"Content-Length: 0\r\n\r\n", {401}),
            ("token one character short",
             f"POST /api/record/stop HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer {TOKEN[:-1]}\r\n"
             f"Content-Length: 0\r\n\r\n".encode(), {401}),
            ("token in the wrong scheme",
             f"POST /api/record/stop HTTP/1.1\r\nHost: x\r\nAuthorization: Basic {TOKEN}\r\n"
             f"Content-Length: 0\r\n\r\n".encode(), {401}),
            ("record name escaping record_dir",
             f"POST /api/record/start HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer {TOKEN}\r\n"
             f"Content-Length: 22\r\n\r\n{{\"name\": \"../../evil\"}}".encode(), {400}),
            ("record body not JSON",
             f"POST /api/record/start HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer {TOKEN}\r\n"
             "Content-Length: 5\r\n\r\n".encode() + b"{nope", {400}),
            ("unknown control endpoint",
             f"POST /api/head/home HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer {TOKEN}\r\n"
             f"Content-Length: 0\r\n\r\n".encode(), {404}),
        ]
        failures = []
        four_xx = 0
        for what, data, want in cases:
            code = raw(o, data)
            print(f"{what}: {code}")
            if code not in want:
                failures.append(f"{what}: got {code}, want one of {sorted(want)}")
            if 400 <= code < 500:
                four_xx += 1
        if failures:
            fail("; ".join(failures))
        # Still alive and serving after all that.
        if o.get("/api/status")[0] != 200 or o.get("/snapshot.jpg")[0] != 200:
            fail("the server stopped answering after the bad requests")
        counted = o.metric("ocellus_http_bad_requests_total") - bad_before
        if counted < four_xx:
            fail(f"{four_xx} requests got 4xx but ocellus_http_bad_requests_total rose by {counted}")
        if o.metric("ocellus_recording_active") != 0:
            fail("a refused request started a recording")
        print(f"{four_xx} bad requests answered 4xx and counted ({counted})")
    finally:
        o.check_clean_exit()
    print("ok")


if __name__ == "__main__":
    main()
