"""daemon_abuse.py - clients that misbehave, for daemon_trust.sh (stdlib only). Each command
prints what it measured and exits 0 only if the daemon behaved.

usage: daemon_abuse.py slowloris SOCK TIMEOUT_S  headers trickled byte by byte: a 408 answer
                                                 within 3 x TIMEOUT_S, the connection closed
       daemon_abuse.py flood SOCK N              N connections held open at once: each one
                                                 past the daemon's limit gets a 503 answer (not
                                                 a reset); afterwards the daemon answers 200
                                                 again (within 10 s of the closes)
       daemon_abuse.py sweep SOCK POINTS         a sweep of POINTS new jobs on one connection
                                                 while another asks /v1/status: the sweep is
                                                 answered 201 with every job, and /v1/status
                                                 was answered while it was being inserted
"""
import json
import resource
import socket
import sys
import threading
import time

sys.path.insert(0, __import__("os").path.dirname(__file__))
import dq  # noqa: E402


def connect(sock):
    """a connection; a full listen backlog (EAGAIN) is waited out, for at most 10 s"""
    for _ in range(1000):
        s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        s.settimeout(30)
        try:
            s.connect(sock)
            return s
        except BlockingIOError:
            s.close()
            time.sleep(0.01)
    raise SystemExit("cannot connect to %s: the backlog stays full" % sock)


def read_status(s):
    data = b""
    while b"\r\n" not in data:
        chunk = s.recv(4096)
        if not chunk:
            return None
        data += chunk
    return int(data.split(b" ", 2)[1])


def cmd_slowloris(sock, timeout_s):
    s = connect(sock)
    t0 = time.monotonic()
    s.sendall(b"GET /v1/status HTTP/1.1\r\nHost: x\r\n")
    s.setblocking(False)
    got, closed = None, False
    while time.monotonic() - t0 < 3 * timeout_s:
        try:
            s.send(b"X")  # one more byte of a header that never ends
        except OSError:
            closed = True
        try:
            data = s.recv(4096)
            if data:
                got = int(data.split(b" ", 2)[1])
            else:
                closed = True
        except BlockingIOError:
            pass
        if closed:
            break
        time.sleep(0.2)
    dt = time.monotonic() - t0
    print("slowloris: status %s after %.1f s, closed %s" % (got, dt, closed))
    return 0 if got == 408 and closed and dt >= 0.8 * timeout_s else 1


def cmd_flood(sock, n):
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    resource.setrlimit(resource.RLIMIT_NOFILE, (min(hard, n + 256), hard))
    conns, refused = [], 0
    for _ in range(n):
        s = connect(sock)
        conns.append(s)
    answered = {}
    for s in conns:  # a connection over the limit is answered at once, the others not at all
        s.setblocking(False)
    time.sleep(0.5)  # let the daemon accept them all (bounded: the checks below poll)
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        for i, s in enumerate(conns):
            if i in answered:
                continue
            try:
                data = s.recv(4096)
                answered[i] = int(data.split(b" ", 2)[1]) if data else "reset"
            except BlockingIOError:
                pass
            except ConnectionResetError:
                answered[i] = "reset"
        if len(answered) >= n - 1024:
            break
        time.sleep(0.1)
    codes = {}
    for v in answered.values():
        codes[v] = codes.get(v, 0) + 1
    for s in conns:
        s.close()
    # the daemon sees the 1100 closes on its next loop turns (slowly under the sanitizers and
    # a loaded machine): until then it is still at its limit and rightly answers 503; it must
    # answer 200 again once they are seen, within 10 s
    deadline = time.monotonic() + 10
    while True:
        status, _ = dq.request(sock, "GET", "/v1/status")
        if status == 200 or time.monotonic() > deadline:
            break
        time.sleep(0.1)
    print("flood: %d connections; answers of the extra ones: %s; /v1/status after: %d"
          % (n, codes, status))
    refused = codes.get(503, 0)
    return 0 if refused == n - 1024 and "reset" not in codes and status == 200 else 1


def cmd_sweep(sock, points):
    seeds = points // 100
    body = json.dumps({"name": "big", "mu": [0.5 + 0.001 * i for i in range(10)],
                       "gamma": [0.2 + 0.01 * g for g in range(10)], "seeds": list(range(seeds)),
                       "n": 256, "cycles": 3})
    out = {}

    def post():
        out["status"], data = dq.request(sock, "POST", "/v1/sweeps", body)
        out["reply"] = json.loads(data)

    t = threading.Thread(target=post)
    c = dq.UnixConnection(sock)
    t.start()
    n_status = 0
    while t.is_alive():
        status, _ = dq.request(sock, "GET", "/v1/status", conn=c)
        n_status += status == 200
    t.join()
    r = out["reply"]
    print("sweep: %d %s jobs %s created; /v1/status answered %d times meanwhile"
          % (out["status"], r.get("jobs"), r.get("created"), n_status))
    return 0 if out["status"] == 201 and r["created"] == points and n_status >= 5 else 1


def main():
    cmd, sock = sys.argv[1], sys.argv[2]
    if cmd == "slowloris":
        return cmd_slowloris(sock, float(sys.argv[3]))
    if cmd == "flood":
        return cmd_flood(sock, int(sys.argv[3]))
    if cmd == "sweep":
        return cmd_sweep(sock, int(sys.argv[3]))
    print(__doc__)
    return 2


if __name__ == "__main__":
    sys.exit(main())
