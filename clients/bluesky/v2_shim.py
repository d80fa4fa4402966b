#!/usr/bin/env python3
"""A stand-in for API v2 in front of a v1 service, to exercise the client's v2 path before the
service speaks it (issue 12). Not a model of v2's behaviour: it only speaks its wire.

  v2_shim.py --listen 127.0.0.1:18200 --backend http://127.0.0.1:8080

POST /v1/conflicts: `state_time` is taken off and the rest forwarded (the backend must take
`reaction_s`, `execution_delay_s`, `bank_deg`, `min_improvement_kg` and `supersedes`, as the
service does since issue 12's first steps); every order and breakpoint of every advisory event
gets its `t_s` counted from state_time (v1 counts from the arrival), every order `at` =
state_time + t_s, the advisory `assumptions` (the request's reaction_s, execution_delay_s,
bank_deg), and every heading and track made true as v2 gives them (v1's are its plane's: each
segment's offset between the true bearing of its breakpoints and its `track_deg` is added to
the segment's headings, tracks and the orders that start it). A request with no aircraft is
answered as v2 would (422 at /aircraft only), so the client's detection says v2. Everything
else is passed on. Only the standard library is used.
"""

import argparse
import datetime
import http.client
import http.server
import json
import math
import time
import urllib.parse

ASSUMED = ("reaction_s", "execution_delay_s", "bank_deg")


def true_bearing_deg(p0, p1):
    lat0, lat1 = math.radians(p0["lat_deg"]), math.radians(p1["lat_deg"])
    dlon = math.radians(p1["lon_deg"] - p0["lon_deg"])
    return math.degrees(math.atan2(math.sin(dlon) * math.cos(lat1),
                                   math.cos(lat0) * math.sin(lat1) - math.sin(lat0) * math.cos(lat1) * math.cos(dlon)))


def wrap_deg(d):
    return (d + 180.0) % 360.0 - 180.0


def as_v2(adv, assumptions, st, shift_s):
    """One v1 advisory as v2 words it: times from state_time, `at`, `assumptions`, true
    headings."""
    adv["assumptions"] = assumptions
    for a in adv["aircraft"]:
        pts = a["trajectory"]
        offsets = [0.0] * len(pts)
        for k in range(len(pts) - 1):
            if "lat_deg" in pts[k]:
                off = wrap_deg(true_bearing_deg(pts[k], pts[k + 1]) - pts[k]["track_deg"])
                offsets[k] = off if abs(off) < 5.0 else 0.0
        if len(pts) > 1:
            offsets[-1] = offsets[-2]
        for p, off in zip(pts, offsets):
            p["t_s"] = round(p["t_s"] + shift_s, 3)
            for key in ("track_deg", "heading_deg"):
                if key in p:
                    p[key] = round((p[key] + off) % 360.0, 3)
        for o in a["orders"]:
            after = [k for k, p in enumerate(pts) if p["t_s"] >= o["t_s"] + shift_s - 0.5]
            off = offsets[after[0] if after else len(pts) - 1]
            o["t_s"] = round(o["t_s"] + shift_s, 3)
            o["at"] = rfc3339(st + o["t_s"])
            if o.get("heading_deg") is not None:
                o["heading_deg"] = round((o["heading_deg"] + off) % 360.0, 3)
    return adv


def rfc3339(t):
    return datetime.datetime.fromtimestamp(t, tz=datetime.timezone.utc).isoformat(
        timespec="milliseconds").replace("+00:00", "Z")


class Shim(http.server.BaseHTTPRequestHandler):
    backend = ("127.0.0.1", 8080)
    protocol_version = "HTTP/1.1"

    def log_message(self, *args):
        pass

    def do_GET(self):
        conn = http.client.HTTPConnection(*self.backend, timeout=60)
        conn.request("GET", self.path)
        resp = conn.getresponse()
        body = resp.read()
        self.send_response(resp.status)
        self.send_header("Content-Type", resp.getheader("Content-Type", "text/plain"))
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)

    def do_POST(self):
        arrival = time.time()
        body = json.loads(self.rfile.read(int(self.headers.get("Content-Length", 0))))
        if not body.get("aircraft"):
            problem = json.dumps({"type": "about:blank", "title": "Unprocessable Entity", "status": 422,
                                  "detail": "the conflict cannot be resolved as given",
                                  "errors": [{"pointer": "/aircraft", "reason": "must hold at least one aircraft"}]})
            return self.reply(422, problem.encode(), "application/problem+json")
        state_time = body.get("state_time")
        st = datetime.datetime.fromisoformat(state_time.replace("Z", "+00:00")).timestamp() if state_time else arrival
        shift_s = arrival - st
        assumptions = {k: body[k] for k in ASSUMED if k in body}
        body.pop("state_time", None)
        conn = http.client.HTTPConnection(*self.backend, timeout=60)
        conn.request("POST", self.path, json.dumps(body),
                     {"Content-Type": "application/json", "Accept": self.headers.get("Accept", "")})
        resp = conn.getresponse()
        if resp.status != 200:
            return self.reply(resp.status, resp.read(), resp.getheader("Content-Type", "text/plain"))
        self.send_response(200)
        self.send_header("Content-Type", "text/event-stream")
        self.send_header("Location", resp.getheader("Location", ""))
        self.send_header("Connection", "close")
        self.end_headers()
        event = None
        while True:
            raw = resp.readline()
            if not raw:
                break
            line = raw.decode()
            if line.startswith("event:"):
                event = line[6:].strip()
            elif line.startswith("data:") and event == "advisory":
                adv = as_v2(json.loads(line[5:]), assumptions, st, shift_s)
                line = "data: " + json.dumps(adv) + "\n"
            self.wfile.write(line.encode())
            self.wfile.flush()
        self.close_connection = True

    def reply(self, status, payload, ctype):
        self.send_response(status)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(payload)))
        self.end_headers()
        self.wfile.write(payload)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--listen", default="127.0.0.1:18200")
    p.add_argument("--backend", default="http://127.0.0.1:8080")
    args = p.parse_args()
    b = urllib.parse.urlsplit(args.backend)
    Shim.backend = (b.hostname, b.port or 80)
    host, port = args.listen.rsplit(":", 1)
    server = http.server.ThreadingHTTPServer((host, int(port)), Shim)
    print(f"listening on http://{host}:{server.server_address[1]}", flush=True)
    server.serve_forever()


if __name__ == "__main__":
    main()
