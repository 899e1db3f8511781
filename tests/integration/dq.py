"""dq.py - the daemon tests' client for demqd's API over its Unix socket (stdlib only:
http.client on AF_UNIX). Polling is bounded (a limit in seconds), never a fixed sleep.

usage: dq.py req SOCK METHOD PATH [BODY]       prints "STATUS BODY"; exit 0 on 2xx
       dq.py get SOCK PATH EXPR                 prints EXPR evaluated with j = the JSON reply
       dq.py wait SOCK PATH EXPR LIMIT_S        polls PATH until EXPR (with j) is true
       dq.py up SOCK LIMIT_S                    waits until /v1/status answers
       dq.py clients SOCK CLIENTS REQUESTS DISTINCT PACKING
                                                concurrent submitters with duplicates
       dq.py garbage SOCK                       non-HTTP bytes: 400 JSON or a closed connection
"""
import http.client
import json
import os
import random
import socket
import sys
import threading
import time


class UnixConnection(http.client.HTTPConnection):
    def __init__(self, path, timeout=60):
        super().__init__("localhost", timeout=timeout)
        self.unix_path = path

    def connect(self):
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self.sock.settimeout(self.timeout)
        self.sock.connect(self.unix_path)


def request(sock, method, path, body=None, conn=None):
    c = conn or UnixConnection(sock)
    headers = {"Content-Type": "application/json"} if body is not None else {}
    c.request(method, path, body=body, headers=headers)
    r = c.getresponse()
    data = r.read().decode()
    if conn is None:
        c.close()
    return r.status, data


def evaluate(expr, j):
    return eval(expr, {"j": j, "json": json, "len": len, "all": all, "any": any, "sum": sum,
                       "min": min, "max": max, "sorted": sorted})


def cmd_wait(sock, path, expr, limit):
    end = time.time() + float(limit)
    last = None
    while time.time() < end:
        try:
            status, data = request(sock, "GET", path)
            last = data
            if status == 200 and evaluate(expr, json.loads(data)):
                return 0
        except (OSError, http.client.HTTPException) as e:
            last = repr(e)
        time.sleep(0.1)
    print("wait: %s on %s not true after %s s; last: %s" % (expr, path, limit, last[:2000]
                                                            if last else None))
    return 1


def cmd_up(sock, limit):
    end = time.time() + float(limit)
    while time.time() < end:
        try:
            if request(sock, "GET", "/v1/status")[0] == 200:
                return 0
        except (OSError, http.client.HTTPException):
            pass
        time.sleep(0.05)
    print("up: no daemon on %s after %s s" % (sock, limit))
    return 1


def cmd_clients(sock, n_clients, n_requests, n_distinct, packing):
    """Each client keeps one connection (a new one every 50 requests) and submits random points
    out of n_distinct, half of them with a sweep name: many duplicates, racing each other."""
    statuses, errors, drawn = {}, [], {}
    lock = threading.Lock()

    def client(i):
        rng = random.Random(i)
        conn = None
        for r in range(n_requests):
            if r % 50 == 0:
                if conn:
                    conn.close()
                conn = UnixConnection(sock)
            k = rng.randrange(n_distinct)
            job = {"mu": 0.1 * (k % 5), "gamma": 0.01 * (1 + k // 5), "seed": 7, "n": 256,
                   "cycles": 3, "packing": packing}
            if r % 2:
                job["sweep"] = "clients-%d" % (k % 3)
            with lock:
                drawn.setdefault(k, set()).add(job.get("sweep"))
            try:
                status, data = request(sock, "POST", "/v1/jobs", json.dumps(job), conn)
                with lock:
                    statuses[status] = statuses.get(status, 0) + 1
                    if status not in (200, 201):
                        errors.append(data)
            except (OSError, http.client.HTTPException) as e:
                with lock:
                    errors.append(repr(e))
                conn = UnixConnection(sock)
        conn.close()

    threads = [threading.Thread(target=client, args=(i,)) for i in range(n_clients)]
    t0 = time.time()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    dt = time.time() - t0
    print("clients: %d x %d requests in %.1f s: %s; errors: %d %s" % (
        n_clients, n_requests, dt, statuses, len(errors), errors[:3]))
    sweeps = {}
    for k, names in drawn.items():
        for name in names - {None}:
            sweeps[name] = sweeps.get(name, 0) + 1
    # what must exist: one job per distinct point, each in the sweeps it was submitted with
    print("expect %d %s" % (len(drawn), json.dumps(sweeps, sort_keys=True)))
    return 0 if not errors else 1


def cmd_garbage(sock):
    rng = random.Random(1)
    payloads = [bytes(rng.randrange(256) for _ in range(4096)), b"\x00" * 100,
                b"GET /v1/status HTTP/1.1\r\nHost: x\r\nContent-Length: -5\r\n\r\n",
                b"HELLO WORLD\r\n\r\n", b"GET / HTTP/9.9\r\n\r\n"]
    bad = 0
    for p in payloads:
        s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        s.settimeout(10)
        s.connect(sock)
        try:
            s.sendall(p)
            s.shutdown(socket.SHUT_WR)
            reply = b""
            while True:
                chunk = s.recv(65536)
                if not chunk:
                    break
                reply += chunk
        except OSError:
            reply = b""  # reset: a closed connection
        s.close()
        if reply:
            head, _, body = reply.partition(b"\r\n\r\n")
            status = int(head.split()[1])
            ok = 400 <= status < 500 and "error" in json.loads(body)
            print("garbage %r...: %d %s" % (p[:16], status, body.decode(errors="replace")[:100]))
        else:
            ok = True
            print("garbage %r...: connection closed" % p[:16])
        bad += not ok
    return 1 if bad else 0


def main():
    cmd, sock = sys.argv[1], sys.argv[2]
    a = sys.argv[3:]
    if cmd == "req":
        status, data = request(sock, a[0], a[1], a[2] if len(a) > 2 else None)
        print(status, data.strip())
        return 0 if 200 <= status < 300 else 1
    if cmd == "get":
        status, data = request(sock, "GET", a[0])
        if status != 200:
            print(status, data)
            return 1
        out = evaluate(a[1], json.loads(data))
        print(" ".join(map(str, out)) if isinstance(out, (list, tuple)) else out)
        return 0
    if cmd == "wait":
        return cmd_wait(sock, a[0], a[1], a[2])
    if cmd == "up":
        return cmd_up(sock, a[0])
    if cmd == "clients":
        return cmd_clients(sock, int(a[0]), int(a[1]), int(a[2]), a[3])
    if cmd == "garbage":
        return cmd_garbage(sock)
    print(__doc__)
    return 64


if __name__ == "__main__":
    sys.exit(main())
