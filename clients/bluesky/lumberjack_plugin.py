"""BlueSky plugin: lumberjack resolves the conflicts BlueSky's own detection sees.

In BlueSky:

    PLUGIN LOAD LUMBERJACK
    ASAS ON                                   # BlueSky's conflict detection (RESO stays OFF)
    LUMBERJACK http://127.0.0.1:8080 2 0      # service, deadline_s, pilots' late execution (s)

Every `check_s` of simulated time the plugin reads BlueSky's conflict pairs (its state-based
look-ahead, `ASAS`'s `DTLOOK`, 300 s by default). A pair that no running plan covers becomes a
cluster (the pair, the aircraft near it, the members of the plans it touches), whose state is
POSTed to lumberjack: lat/lon, true airspeed, ground speed and track, altitude, vertical rate
and cleared level, type, the route's next waypoints and the exit, the wind. The plugin then
follows the event stream to its `done`, holding the simulation meanwhile, and plays the
stream back on the simulation's clock (see "Two clocks" below): each advisory becomes the
current plan at the moment it was received, and the orders of the current plan are issued at
their times as BlueSky commands (HDG, SPD as Mach or CAS converted from the ordered true
airspeed at the aircraft's altitude, DIRECT, and `ALT acid level vspd` for a `climb` or
`descend`: the order's `level_ft` at its `vertical_rate_fpm`, negative down). When the picture
changes (a conflict pair outside the plan, a planned aircraft in a conflict pair more than
`replan_nm` off its planned track beyond the plan's `buffer_nm`, or more than `replan_ft` off
its planned levels: see `off_plan_ft`; or, with no conflict to take, an aircraft of a plan
drifts off it in position, level or speed: `drifted`) it re-plans, superseding its own request
(`"supersedes": "<id>"`, API v2), and counts the re-plans and the orders they changed. For the
Monte Carlo (`perturb`) the requests can state a wind other than BlueSky's, each order can be
executed after a drawn delay and each aircraft climb slower than ordered; with `NOISE ON` it
sees BlueSky's ADS-B reports, altitudes tracked (`Tracker`). The fields of `request_extra` (a scenario's
`vertical_orders` and `levels`) go into every request; the `levels` band is capped at the
highest whole thousand of feet every aircraft of the cluster can fly in BlueSky (its `hmax`).

Two clocks. BlueSky runs faster than real time; lumberjack runs on the wall clock. At a
request the plugin notes the simulation time `t0` and the wall time `w0` (sent as
`state_time` with API v2). The simulation does not step while the solve runs, so the state
the service solves is the state it is shown. An event received at wall time `w` was emitted
`w - w0` seconds after `state_time`; on resuming, the plugin makes it current at simulation
time `t0 + (w - w0)`, exactly when a real-time client would have had it. An order timed
`t_s` after `state_time` (`at` = `state_time` + `t_s`; with API v1 `t_s` counts from the
request's arrival, a few ms after `w0`) is issued at simulation time `t0 + t_s`, plus the
pilots' `late_s` in the delayed runs. An order whose time is earlier than its advisory's
emission plus `reaction_s` (less DELIVERY_S, as the emission is the client's receipt) arrived
in the past: it is counted (`orders_in_past`), and if it belongs to the current plan it is
issued as soon as it is known.

The controller's choice (issue 24). With `choose` set to a label of the service's
alternatives (`fewest-clearances`, `horizontal-only`, `vertical-only`, `speed-only`,
`preferred-movers`; `least-fuel`, the default, is the advisory stream itself), a request's
plan is the stream of that label's `alternative` events instead of its advisories, each made
current when it was received, exactly as advisories are; a request whose stream carried no
alternative of that label flies its least-fuel advisories, and is counted
(`choice_fallbacks`, beside `choice_flown`).

Only the standard library, numpy and BlueSky are used. `closed_loop.py` beside this file
drives it headless and measures; README.md says how.
"""

import datetime
import http.client
import json
import math
import random
import time
import urllib.parse

import numpy as np

import bluesky as bs
from bluesky import core, stack
from bluesky.tools import aero

NM_M = 1852.0
FT_M = 0.3048
KT_MS = 1852.0 / 3600.0
FPM_MS = 0.3048 / 60.0
LEVEL_FPM = 300.0  # below this the service counts a rate as level (ADS-B noise)
MACH_FROM_FT = 28000.0
EXIT_AHEAD_NM = 60.0
MAX_REQUEST_AIRCRAFT = 24  # the service's default --max-aircraft  # exit given to an aircraft already past its last waypoint  # speed orders as Mach from this altitude up, as CAS below
VERTICAL_KINDS = ("climb", "descend")
# BlueSky's vertical acceleration (traffic.py, update_airspeed: 300 ft/min gained per second),
# so that a level change flown on time is behind a plan that starts it at full rate by up to
# rate / VS_ACCEL_FPM_PER_S seconds.
VS_ACCEL_FPM_PER_S = 300.0
# The emission time of an event is taken when the client receives it, so a loopback delivery
# delay is allowed before an order counts as arrived in the past.
DELIVERY_S = 0.25
# The plan the client flies by default: the advisories themselves.
LEAST_FUEL = "least-fuel"


def init_plugin():
    """BlueSky's plugin entry point."""
    global client
    client = LumberjackClient()
    return {"plugin_name": "LUMBERJACK", "plugin_type": "sim"}


def plan_key(adv):
    """What makes two plans the same: every aircraft's orders, as worded, at their times."""
    return sorted((a["callsign"], sorted((round(o["t_s"]), o["text"]) for o in a["orders"])) for a in adv["aircraft"])


def utc_rfc3339(wall_s):
    """A wall time (s since the epoch) as RFC 3339 UTC with milliseconds."""
    t = datetime.datetime.fromtimestamp(wall_s, tz=datetime.timezone.utc)
    return t.isoformat(timespec="milliseconds").replace("+00:00", "Z")


def true_bearing_deg(p0, p1):
    """The initial great-circle bearing from one breakpoint (lat_deg, lon_deg) to another."""
    lat0, lat1 = math.radians(p0["lat_deg"]), math.radians(p1["lat_deg"])
    dlon = math.radians(p1["lon_deg"] - p0["lon_deg"])
    return math.degrees(math.atan2(math.sin(dlon) * math.cos(lat1),
                                   math.cos(lat0) * math.sin(lat1) - math.sin(lat0) * math.cos(lat1) * math.cos(dlon)))


def level_changes(pts):
    """The level changes of a planned trajectory, from its breakpoints' `alt_ft`: a list of
    (start t_s, planned level-off t_s, level left ft, level cleared to ft, rate ft/min), the
    segments climbing (or descending) one after the other taken as one change."""
    changes = []
    for p0, p1 in zip(pts, pts[1:]):
        dz_ft = p1["alt_ft"] - p0["alt_ft"]
        if abs(dz_ft) < 1.0:
            continue
        rate = max(abs(dz_ft) / max(p1["t_s"] - p0["t_s"], 1e-9) * 60.0, abs(p0.get("vertical_rate_fpm", 0.0)))
        last = changes[-1] if changes else None
        if last and last[1] == p0["t_s"] and (last[3] - last[2]) * dz_ft > 0:
            changes[-1] = (last[0], p1["t_s"], last[2], p1["alt_ft"], max(last[4], rate))
        else:
            changes.append((p0["t_s"], p1["t_s"], p0["alt_ft"], p1["alt_ft"], rate))
    return changes


def planned_alt_ft(pts, t_s):
    """The plan's altitude at `t_s`: linear between breakpoints, at the last one's rate after it."""
    if t_s <= pts[0]["t_s"]:
        return pts[0]["alt_ft"]
    for p0, p1 in zip(pts, pts[1:]):
        if t_s <= p1["t_s"]:
            f = (t_s - p0["t_s"]) / max(p1["t_s"] - p0["t_s"], 1e-9)
            return p0["alt_ft"] + f * (p1["alt_ft"] - p0["alt_ft"])
    last = pts[-1]
    return last["alt_ft"] + last.get("vertical_rate_fpm", 0.0) * (t_s - last["t_s"]) / 60.0


def planned_band_ft(pts, t_s, delay_s):
    """(lowest, highest) altitude, ft, at which an aircraft is on its plan vertically at `t_s`:
    the plan's altitude then, and, from the start of each planned level change until its
    planned level-off plus `delay_s` (the order executed that late) plus BlueSky's time to
    reach the rate, anywhere between the level it leaves and the level it is cleared to (it
    may start up to `delay_s` late and level off as late)."""
    lo = hi = planned_alt_ft(pts, t_s)
    for start_s, end_s, from_ft, to_ft, rate_fpm in level_changes(pts):
        if start_s <= t_s <= end_s + delay_s + rate_fpm / VS_ACCEL_FPM_PER_S:
            lo, hi = min(lo, from_ft, to_ft), max(hi, from_ft, to_ft)
    return lo, hi


# With NOISE ON, BlueSky's ADS-B altitudes carry a 100 ft standard error (adsbmodel.py,
# `transerror`), redrawn every step: the client tracks each altitude (TRACK_TAU_S).
TRACK_TAU_S = 10.0


class Tracker:
    """What the client sees of each aircraft with `NOISE ON`: BlueSky's ADS-B positions as
    they are (their noise, 1e-4 degrees, is 0.006 NM) and an altitude filtered from the noisy
    ADS-B ones, predicted with the reported vertical rate and pulled towards each report with
    time constant TRACK_TAU_S (its error about 16 ft at 0.5 s steps, lagging a level-off by
    less than that). Without noise, the simulation's own state."""

    def __init__(self):
        self.alt_ft = {}
        self.t_s = None

    def update(self):
        adsb = bs.traf.adsb
        if not adsb.transnoise:
            return
        now = bs.sim.simt
        dt = 0.0 if self.t_s is None else max(now - self.t_s, 0.0)
        self.t_s = now
        k = 1.0 - math.exp(-dt / TRACK_TAU_S)
        seen = {}
        for i, acid in enumerate(bs.traf.id):
            meas = float(adsb.alt[i] / FT_M)
            if acid not in self.alt_ft:
                seen[acid] = meas
                continue
            pred = self.alt_ft[acid] + float(adsb.vs[i] / FPM_MS) * dt / 60.0
            seen[acid] = pred + k * (meas - pred)
        self.alt_ft = seen

    def __call__(self, i):
        """(lat deg, lon deg, altitude ft) of aircraft `i`."""
        if not bs.traf.adsb.transnoise:
            return float(bs.traf.lat[i]), float(bs.traf.lon[i]), float(bs.traf.alt[i] / FT_M)
        adsb = bs.traf.adsb
        alt_ft = self.alt_ft.get(bs.traf.id[i], float(adsb.alt[i] / FT_M))
        return float(adsb.lat[i]), float(adsb.lon[i]), alt_ft


def parse_rfc3339(text):
    return datetime.datetime.fromisoformat(text.replace("Z", "+00:00")).timestamp()


class Service:
    """The HTTP side: one lumberjack at `url`, its API version, its event streams."""

    def __init__(self, url, api="auto", timeout_s=60.0):
        parts = urllib.parse.urlsplit(url)
        self.host, self.port = parts.hostname, parts.port or 80
        self.timeout_s = timeout_s
        if api == "auto":
            self.api, self.execution = self.detect()
        else:
            self.api, self.execution = api.split("+")[0], api != "v1"

    @property
    def label(self):
        """The API as the results name it: v2, v1+execution or v1."""
        return "v1+execution" if self.api == "v1" and self.execution else self.api

    def connect(self):
        return http.client.HTTPConnection(self.host, self.port, timeout=self.timeout_s)

    def refused_only_for_aircraft(self, probe):
        """Whether a request with no aircraft is refused (422) for its aircraft alone: the
        service knows every other field of `probe`."""
        conn = self.connect()
        try:
            conn.request("POST", "/v1/conflicts", json.dumps(dict(probe, aircraft=[])),
                         {"Content-Type": "application/json"})
            resp = conn.getresponse()
            body = resp.read().decode("utf-8", "replace")
        finally:
            conn.close()
        try:
            pointers = [e.get("pointer", "") for e in json.loads(body).get("errors", [])]
        except (ValueError, AttributeError):
            return False
        return resp.status == 422 and pointers == ["/aircraft"]

    def detect(self):
        """(api, execution). API v2 (issue 12's wire: `state_time` accepted, orders with `at`,
        advisories with `assumptions`) when a request with no aircraft but every v2 field is
        refused at `/aircraft` only. Else v1; `execution` says whether it takes the execution
        fields all the same (`reaction_s`, `execution_delay_s`, `bank_deg`, and `supersedes`
        with them: the v1 of issue 12's first steps, which already promises every order
        `reaction_s` after its advisory, times counted from the request's arrival), tried the
        same way without `state_time`."""
        fields = {"reaction_s": 10, "execution_delay_s": 10, "bank_deg": 25}
        if self.refused_only_for_aircraft(dict(fields, state_time=utc_rfc3339(time.time()))):
            return "v2", True
        return "v1", self.refused_only_for_aircraft(fields)

    def stream(self, request):
        """POSTs a request and reads its event stream to the end. Returns (status, id,
        events, body) with events as (wall time received, event name, data)."""
        for _attempt in range(10):
            conn = self.connect()
            conn.request("POST", "/v1/conflicts", json.dumps(request),
                         {"Content-Type": "application/json", "Accept": "text/event-stream"})
            resp = conn.getresponse()
            if resp.status == 503:
                wait_s = float(resp.getheader("Retry-After", "1"))
                resp.read()
                conn.close()
                time.sleep(min(wait_s, 5.0))
                continue
            if resp.status != 200:
                body = resp.read().decode("utf-8", "replace")
                conn.close()
                return resp.status, None, [], body
            conflict_id = (resp.getheader("Location") or "").rsplit("/", 1)[-1]
            events, name, data = [], None, []
            while True:
                raw = resp.readline()
                if not raw:
                    break
                line = raw.decode("utf-8").rstrip("\r\n")
                if line.startswith(":"):
                    continue
                if line == "":
                    if name is not None:
                        events.append((time.time(), name, json.loads("\n".join(data))))
                        if name == "done":
                            break
                    name, data = None, []
                elif line.startswith("event:"):
                    name = line[6:].strip()
                elif line.startswith("data:"):
                    data.append(line[5:].lstrip())
            conn.close()
            return 200, conflict_id, events, ""
        return 503, None, [], "every solve slot stayed busy"


class Plan:
    """One request's stream, replayed on the simulation clock."""

    def __init__(self, conflict_id, t0, w0, request, members, names, nominal_spd, advisories, cover_until):
        self.id = conflict_id
        self.t0 = t0  # simulation time of state_time
        self.w0 = w0  # wall time of state_time
        self.request = request
        self.members = set(members)
        self.names = names  # acid -> {lumberjack waypoint name: BlueSky waypoint name}
        self.nominal_spd = nominal_spd  # acid -> true airspeed (kt) at the request
        self.advisories = advisories  # [(emit_s, advisory)], in order of arrival
        self.current = None  # seq of the current advisory
        self.issued = {a: [] for a in members}  # acid -> orders issued, as (t_s, text)
        self.cover_until = cover_until
        self.alive = True

    def final(self):
        return self.advisories[-1][1] if self.advisories else None


class LumberjackClient(core.Entity):
    """The plugin's state: settings, running plans, the order queue, the statistics."""

    def __init__(self):
        super().__init__()
        self.service = None
        self.deadline_s = 2.0
        self.late_s = 0.0  # pilots' execution delay in the simulation (0 or execution_delay_s)
        self.reaction_s = 10.0
        self.execution_delay_s = 10.0
        self.bank_deg = 25.0  # BlueSky's default bank (autopilot bankdef)
        self.turns = "true"  # or "absolute": how a turn order's heading becomes an HDG (heading())
        self.check_s = 1.0
        self.context_nm = 12.0  # an aircraft whose straight-line CPA with the cluster is this close joins it
        self.context_look_s = 600.0
        self.max_cluster = 12
        self.replan_nm = 1.5
        # RVSM's large height deviation: 300 ft from the cleared level.
        self.replan_ft = 300.0
        # A true airspeed this far off the plan's (a Mach held through a level change, a
        # pilot's own speed) re-plans: 10 kt is 1.7 NM in ten minutes.
        self.replan_kt = 10.0
        # A plan re-posted for drift is not re-posted again for this long (simulated s): its
        # successor needs its first advisory current before it can be judged.
        self.replan_every_s = 60.0
        self.request_extra = {}
        self.verbose = False
        self.choose = LEAST_FUEL  # the label flown (`chosen`)
        self.perturb(None)
        self.reset_state()

    def perturb(self, world):
        """The world differing from the picture (closed_loop.py's Monte Carlo, issue 23), or
        None for the plain runs: `forecast_wind` (the wind every request states, instead of
        BlueSky's actual one), `delay_max_s` (each order executed late by a delay drawn from
        0 to it, instead of `late_s`), `rate_factor` (callsign -> the fraction of an order's
        `vertical_rate_fpm` that aircraft climbs or descends at), `seed` (of the draws)."""
        world = world or {}
        self.forecast_wind = world.get("forecast_wind")
        self.delay_max_s = world.get("delay_max_s")
        self.rate_factor = dict(world.get("rate_factor") or {})
        self.rng = random.Random(world.get("seed", 0))
        self.delays = {}

    @property
    def max_late_s(self):
        """The latest any order of this run is executed."""
        return self.late_s if self.delay_max_s is None else max(self.late_s, float(self.delay_max_s))

    def delay_s(self, plan, acid, order):
        """How late the pilot executes an order: `late_s`, or with `delay_max_s` a delay drawn
        once per order from [0, delay_max_s] (the same order, at the same time, in a later
        advisory of the stream keeps its draw: it is one instruction)."""
        if self.delay_max_s is None:
            return self.late_s
        key = (plan.id, acid, round(plan.t0 + order["t_s"], 1), order["text"])
        if key not in self.delays:
            self.delays[key] = self.rng.uniform(0.0, float(self.delay_max_s))
        return self.delays[key]

    def reset_state(self):
        self.plans = {}
        self.queue = []  # [due sim time, counter, callable]
        self.counter = 0
        self.next_check = 0.0
        self.surveilled = Tracker()
        self.cooldown = {}  # frozenset(cluster) -> sim time before which it is not re-requested
        self.replanned = {}  # plan id -> sim time it was last re-posted for drift
        self.stats = {"requests": [], "orders": [], "orders_in_past": 0, "orders_checked": 0,
                      "advisories": 0, "best_effort": 0, "errors": [], "wire_errors": 0, "min_lead_s": math.inf,
                      "vertical_advised": 0, "replans": [], "changed_orders": 0,
                      "choice_flown": 0, "choice_fallbacks": 0}

    def reset(self):
        super().reset()
        self.reset_state()

    def configure(self, url, api="auto", deadline_s=2.0, late_s=0.0, verbose=False, turns="true", request_extra=None,
                  choose=LEAST_FUEL):
        self.service = Service(url, api, timeout_s=deadline_s + 30.0)
        self.choose = (choose or LEAST_FUEL).lower()
        self.request_extra = dict(request_extra or {})
        self.turns = turns
        self.deadline_s = float(deadline_s)
        self.late_s = float(late_s)
        self.verbose = verbose
        return self.service.label

    @stack.command(name="LUMBERJACK")
    def lumberjack(self, url: "txt" = "", deadline_s: float = 2.0, late_s: float = 0.0, api: "txt" = "auto",
                   option: "txt" = "", option2: "txt" = ""):
        """LUMBERJACK url [deadline_s] [late_s] [api] [VERTICAL] [LABEL]: resolve BlueSky's conflicts
        with lumberjack at url (ASAS ON for the detection, RESO OFF); late_s delays every order;
        VERTICAL asks for climb/descend orders too (`vertical_orders`); LABEL flies the latest
        alternative of that label (e.g. fewest-clearances) instead of the least-fuel advisory,
        the advisory when the label never came."""
        if not url:
            state = f"on, {self.service.host}:{self.service.port}, API {self.service.label}" if self.service else "off"
            return True, f"LUMBERJACK is {state}, flying {self.choose}"
        if url.upper() == "OFF":
            self.service = None
            return True, "LUMBERJACK off"
        options = [o for o in (option, option2) if o]
        vertical = any(o.upper() == "VERTICAL" for o in options)
        labels = [o.lower() for o in options if o.upper() != "VERTICAL"]
        extra = {"vertical_orders": True} if vertical else {}
        choose = labels[0] if labels else LEAST_FUEL
        api = self.configure(url, api.lower(), deadline_s, late_s, request_extra=extra, choose=choose)
        levels = ", level changes on" if extra else ""
        return True, (f"LUMBERJACK on: {url}, API {api}, deadline {deadline_s} s, orders {late_s} s late{levels}, "
                      f"flying {choose}")

    # ------------------------------------------------------------------------- the loop
    @core.timed_function(name="LUMBERJACK", dt=0.0)
    def update(self):
        now = bs.sim.simt
        self.surveilled.update()
        while self.queue and self.queue[0][0] <= now + 1e-9:
            _, _, action = self.queue.pop(0)
            action()
        if self.service is None or now < self.next_check:
            return
        self.next_check = now + self.check_s
        for pid in [p for p, plan in self.plans.items() if plan.cover_until <= now]:
            del self.plans[pid]
        cluster, pairs, why = self.uncovered_cluster(now)
        if cluster:
            self.request(cluster, pairs, now, why)

    def schedule(self, due, action):
        self.counter += 1
        self.queue.append([due, self.counter, action])
        self.queue.sort(key=lambda item: (item[0], item[1]))

    # ------------------------------------------------------------------- what to solve
    def plan_of(self, acid):
        for plan in self.plans.values():
            if acid in plan.members:
                return plan
        return None

    def planned(self, acid):
        """(plan, advisory, breakpoints) of the advisory an aircraft's plan is flying now, or
        None (no plan, none current yet, the aircraft gone, a request in x/y)."""
        plan = self.plan_of(acid)
        adv = None
        if plan is not None and plan.current is not None:
            adv = next((a for _, a in plan.advisories if a["seq"] == plan.current), None)
        if adv is None:
            return None
        mine = next((a for a in adv["aircraft"] if a["callsign"] == acid), None)
        if mine is None or bs.traf.id2idx(acid) < 0 or "lat_deg" not in mine["trajectory"][0]:
            return None
        return plan, adv, mine["trajectory"]

    def off_plan(self, acid, now):
        """How far (NM) an aircraft is beyond the room its plan's current advisory keeps around
        it now: its distance to where the breakpoints have it, less the segment's `buffer_nm`
        (the arcs, fly-bys, late orders and speed changes the plan is separated for, which a
        re-plan late in a conflict could only do worse than)."""
        found = self.planned(acid)
        if found is None:
            return 0.0
        plan, _, pts = found
        idx = bs.traf.id2idx(acid)
        t = now - plan.t0
        k = max(i for i, p in enumerate(pts) if p["t_s"] <= t) if t >= pts[0]["t_s"] else 0
        p0 = pts[k]
        if k + 1 < len(pts):
            p1 = pts[k + 1]
            f = (t - p0["t_s"]) / max(p1["t_s"] - p0["t_s"], 1e-9)
            lat = p0["lat_deg"] + f * (p1["lat_deg"] - p0["lat_deg"])
            lon = p0["lon_deg"] + f * (p1["lon_deg"] - p0["lon_deg"])
        else:
            d_nm = p0["ground_speed_kt"] * (t - p0["t_s"]) / 3600.0
            lat = p0["lat_deg"] + d_nm * math.cos(math.radians(p0["track_deg"])) / 60.0
            lon = p0["lon_deg"] + d_nm * math.sin(math.radians(p0["track_deg"])) / (60.0 * math.cos(math.radians(lat)))
        seen_lat, seen_lon, _ = self.surveilled(idx)
        dy = (seen_lat - lat) * 60.0
        dx = (seen_lon - lon) * 60.0 * math.cos(math.radians(lat))
        return max(0.0, math.hypot(dx, dy) - float(p0.get("buffer_nm", 0.0)))

    def off_plan_ft(self, acid, now):
        """How far (ft) an aircraft is outside the levels its plan's current advisory allows it
        now (`planned_band_ft`)."""
        found = self.planned(acid)
        if found is None:
            return 0.0
        plan, adv, pts = found
        delay_s = float((adv.get("assumptions") or {}).get("execution_delay_s", self.execution_delay_s) or 0.0)
        lo, hi = planned_band_ft(pts, now - plan.t0, max(delay_s, self.max_late_s))
        alt_ft = self.surveilled(bs.traf.id2idx(acid))[2]
        return max(0.0, lo - alt_ft, alt_ft - hi)

    def off_plan_kt(self, acid, now):
        """How far (kt) an aircraft's true airspeed is outside the speeds its plan's current
        advisory has it at around now: from `max_late_s` plus 10 s before (an order executed
        late, BlueSky's acceleration) to 60 s after (BlueSky accelerates faster than the plan)."""
        found = self.planned(acid)
        if found is None:
            return 0.0
        plan, _, pts = found
        t = now - plan.t0
        lo_t, hi_t = t - self.max_late_s - 10.0, t + 60.0
        window = [p["speed_kt"] for p in pts if lo_t <= p["t_s"] <= hi_t and "speed_kt" in p]
        before = [p for p in pts if p["t_s"] <= lo_t and "speed_kt" in p]
        if before:
            window.append(before[-1]["speed_kt"])
        if not window:
            return 0.0
        tas_kt = float(bs.traf.tas[bs.traf.id2idx(acid)] / KT_MS)
        return max(0.0, min(window) - tas_kt, tas_kt - max(window))

    def drifted(self, now):
        """The first plan (by id) one of whose aircraft has drifted off it: beyond its buffer by
        more than `replan_nm`, outside its levels by more than `replan_ft`, or off its speeds
        by more than `replan_kt` (`off_plan`, `off_plan_ft`, `off_plan_kt`), with that
        aircraft and how far; None. A plan re-posted for drift waits `replan_every_s`."""
        for pid in sorted(self.plans):
            plan = self.plans[pid]
            if plan.current is None or self.replanned.get(pid, -math.inf) + self.replan_every_s > now:
                continue
            for acid in sorted(plan.members):
                if bs.traf.id2idx(acid) < 0:
                    continue
                off = (self.off_plan(acid, now), self.off_plan_ft(acid, now), self.off_plan_kt(acid, now))
                if off[0] > self.replan_nm or off[1] > self.replan_ft or off[2] > self.replan_kt:
                    return plan, acid, off
        return None

    def uncovered_cluster(self, now):
        """(cluster, its trigger pairs, why): the next cluster to request, `why` "conflict" (a
        conflict pair no plan covers), "off-plan" (a pair of one plan in conflict with one of
        them off it) or "drift" (`drift_cluster`); ([], [], None) when there is none."""
        pairs = sorted({tuple(sorted(pair)) for pair in bs.traf.cd.confpairs})
        trigger = []
        off_plan_pairs = set()
        for a, b in pairs:
            pa, pb = self.plan_of(a), self.plan_of(b)
            if pa is None or pa is not pb:
                trigger.append((a, b))
            else:
                off = {acid: (self.off_plan(acid, now), self.off_plan_ft(acid, now)) for acid in (a, b)}
                if any(nm > self.replan_nm or ft > self.replan_ft for nm, ft in off.values()):
                    trigger.append((a, b))
                    off_plan_pairs.add((a, b))
                    self.stats["replans"].append({"t_sim": round(now, 1), "pair": [a, b], "why": "off-plan",
                                                  "off": {k: [round(nm, 2), round(ft)] for k, (nm, ft) in off.items()}})
        if not trigger:
            return self.drift_cluster(now)
        # The pairs connected to the first one; any other conflict is taken at the next check.
        seed = set(trigger[0])
        grown = True
        while grown:
            grown = False
            for a, b in trigger:
                if (a in seed) != (b in seed):
                    seed |= {a, b}
                    grown = True
        trigger = [(a, b) for a, b in trigger if a in seed]
        cluster = self.grow(seed)
        if len(cluster) > MAX_REQUEST_AIRCRAFT:  # two large plans merged: keep the seed first
            cluster = set(sorted(cluster, key=lambda acid: (acid not in seed, acid))[:MAX_REQUEST_AIRCRAFT])
        key = frozenset(cluster)
        if self.cooldown.get(key, -1.0) > now:
            return [], [], None
        return sorted(cluster), trigger, "off-plan" if off_plan_pairs & set(trigger) else "conflict"

    def drift_cluster(self, now):
        """With no conflict to take: the cluster of a plan one of whose aircraft drifted off it
        (`drifted`), re-posted with `supersedes` so that the service's carry-over keeps what
        still holds; else nothing."""
        found = self.drifted(now)
        if found is None:
            return [], [], None
        plan, acid, (nm, ft, kt) = found
        seed = {m for m in plan.members if bs.traf.id2idx(m) >= 0}
        cluster = self.grow(seed)
        if len(cluster) > MAX_REQUEST_AIRCRAFT:
            cluster = set(sorted(cluster, key=lambda a: (a not in seed, a))[:MAX_REQUEST_AIRCRAFT])
        self.replanned[plan.id] = now
        self.stats["replans"].append({"t_sim": round(now, 1), "plan": plan.id, "why": "drift",
                                      "off": {acid: [round(nm, 2), round(ft), round(kt, 1)]}})
        return sorted(cluster), [], "drift"

    def grow(self, seed):
        """The seed, plus the members of the plans it touches, plus aircraft whose
        straight-line closest approach with a member is within context_nm (vertically
        within 1,000 ft now or closing), nearest first, up to max_cluster."""
        ids = list(bs.traf.id)
        cluster = set(seed)
        for acid in list(cluster):
            plan = self.plan_of(acid)
            if plan is not None:
                cluster |= {m for m in plan.members if m in ids}
        lat0 = float(np.mean(bs.traf.lat))
        x = bs.traf.lon * 60.0 * math.cos(math.radians(lat0))
        y = bs.traf.lat * 60.0
        vx = bs.traf.gseast / KT_MS / 3600.0
        vy = bs.traf.gsnorth / KT_MS / 3600.0
        alt_ft = bs.traf.alt / FT_M
        vs_fpm = bs.traf.vs / FPM_MS
        frontier = list(cluster)
        while frontier and len(cluster) < self.max_cluster:
            i = ids.index(frontier.pop())
            near = []
            for j, other in enumerate(ids):
                if other in cluster:
                    continue
                dx, dy = x[j] - x[i], y[j] - y[i]
                dvx, dvy = vx[j] - vx[i], vy[j] - vy[i]
                v2 = dvx * dvx + dvy * dvy
                t = 0.0 if v2 < 1e-12 else min(max(-(dx * dvx + dy * dvy) / v2, 0.0), self.context_look_s)
                d = math.hypot(dx + dvx * t, dy + dvy * t)
                dz = abs(alt_ft[j] - alt_ft[i])
                closing = (alt_ft[j] - alt_ft[i]) * (vs_fpm[j] - vs_fpm[i]) < 0
                if d < self.context_nm and (dz < 1000.0 or closing):
                    near.append((d, other))
            for _, other in sorted(near):
                if len(cluster) >= self.max_cluster:
                    break
                cluster.add(other)
                frontier.append(other)
        return cluster

    # ------------------------------------------------------------------------ requests
    def aircraft_state(self, acid):
        i = bs.traf.id2idx(acid)
        route = bs.traf.ap.route[i]
        iact = max(route.iactwp, 0)
        wps = list(zip(route.wpname[iact:], route.wplat[iact:], route.wplon[iact:]))
        if not wps or not bs.traf.swlnav[i] and iact >= route.nwp - 1 and self.passed(i, wps[-1]):
            # Past its last waypoint: it flies on, so its exit is ahead on its track.
            d = EXIT_AHEAD_NM / 60.0
            lat = float(bs.traf.lat[i]) + d * math.cos(math.radians(bs.traf.trk[i]))
            lon = float(bs.traf.lon[i]) + d * math.sin(math.radians(bs.traf.trk[i])) / math.cos(math.radians(lat))
            wps = [(f"{acid}X", lat, lon)]
        names = {}
        points = []
        for name, lat, lon in wps:
            names[name.upper()] = name
            points.append({"name": name.upper(), "lat_deg": round(float(lat), 6), "lon_deg": round(float(lon), 6)})
        seen_lat, seen_lon, seen_ft = self.surveilled(i)
        state = {
            "callsign": acid,
            "type": bs.traf.type[i],
            "position": {"lat_deg": round(seen_lat, 6), "lon_deg": round(seen_lon, 6)},
            "altitude_ft": round(seen_ft, 1),
            "speed_kt": round(float(bs.traf.tas[i] / KT_MS), 2),
            "ground_speed_kt": round(float(bs.traf.gs[i] / KT_MS), 2),
            "track_deg": round(float(bs.traf.trk[i]) % 360.0, 2),
            "route": points[:-1],
            "exit": points[-1],
        }
        vs_fpm = float(bs.traf.vs[i] / FPM_MS)
        cleared_ft = float(bs.traf.selalt[i] / FT_M)
        if abs(vs_fpm) >= LEVEL_FPM and (cleared_ft - state["altitude_ft"]) * vs_fpm > 0:
            state["vertical_rate_fpm"] = round(vs_fpm, 1)
            state["cleared_level_ft"] = round(cleared_ft, 1)
        return state, names, state["speed_kt"]

    @staticmethod
    def passed(i, wp):
        """Whether the waypoint is behind the aircraft (more than 90 degrees off its track)."""
        _, lat, lon = wp
        brg = math.degrees(math.atan2((lon - bs.traf.lon[i]) * math.cos(math.radians(lat)), lat - bs.traf.lat[i]))
        return abs((brg - bs.traf.trk[i] + 180.0) % 360.0 - 180.0) > 90.0

    def wind(self, idx):
        if bs.traf.wind.winddim == 0:
            return None
        vn, ve = bs.traf.wind.getdata(bs.traf.lat[idx], bs.traf.lon[idx], bs.traf.alt[idx])
        vn, ve = float(np.mean(vn)) / KT_MS, float(np.mean(ve)) / KT_MS
        speed = math.hypot(vn, ve)
        if speed < 0.5:
            return None
        return {"from_deg": round(math.degrees(math.atan2(-ve, -vn)) % 360.0, 1), "speed_kt": round(speed, 1)}

    def vertical_fields(self, idx):
        """`request_extra` (`vertical_orders` false unless it asks for level changes), with its
        `levels` band (if it does) no higher
        than the highest whole thousand of feet every aircraft of the cluster can fly in
        BlueSky (`perf.hmax`, below the service's ceilings for the A320, B77W and E190)."""
        extra = json.loads(json.dumps(self.request_extra))
        # The service offers level changes by default; a scenario that does not ask for them
        # is a horizontal one, flown as it always was.
        extra.setdefault("vertical_orders", False)
        hmax_m = getattr(bs.traf.perf, "hmax", None)
        if extra.get("vertical_orders") and hmax_m is not None:
            top_ft = math.floor(min(float(hmax_m[i]) for i in idx) / FT_M / 1000.0) * 1000.0
            levels = extra.setdefault("levels", {})
            levels["max_ft"] = min(float(levels.get("max_ft", top_ft)), top_ft)
        return extra

    def request(self, cluster, pairs, now, why="conflict"):
        idx = [bs.traf.id2idx(a) for a in cluster]
        states, names, nominal = [], {}, {}
        for acid in cluster:
            s, n, nom = self.aircraft_state(acid)
            states.append(s)
            names[acid], nominal[acid] = n, nom
        body = {"separation_nm": 5.0, "vertical_separation_ft": 1000.0, "deadline_s": self.deadline_s,
                "aircraft": states}
        body.update(self.vertical_fields(idx))
        wind = self.forecast_wind if self.forecast_wind is not None else self.wind(idx)
        if wind:
            body["wind"] = wind
        touched = [p for p in self.plans.values() if p.members & set(cluster)]
        old = max(touched, key=lambda p: len(p.members & set(cluster)), default=None)
        w0 = time.time()
        if self.service.execution:
            body.update({"reaction_s": self.reaction_s, "execution_delay_s": self.execution_delay_s,
                         "bank_deg": self.bank_deg})
            if old is not None:
                body["supersedes"] = old.id
        if self.service.api == "v2":
            body["state_time"] = utc_rfc3339(w0)
            w0 = parse_rfc3339(body["state_time"])
        status, cid, events, err = self.service.stream(body)
        if status in (404, 409, 422) and "supersedes" in body and "supersedes" in err:
            del body["supersedes"]
            status, cid, events, err = self.service.stream(body)
        record = {"t_sim": now, "aircraft": cluster, "pairs": pairs, "why": why, "status": status, "id": cid,
                  "supersedes": body.get("supersedes"), "api": self.service.label,
                  "solve_wall_s": round(time.time() - w0, 3)}
        self.stats["requests"].append(record)
        if status != 200:
            self.stats["errors"].append(f"t={now:.0f}s {status}: {err[:300]}")
            self.cooldown[frozenset(cluster)] = now + 30.0
            return
        advisories = [(w - w0, data) for w, name, data in events if name == "advisory"]
        done = next((data for _, name, data in events if name == "done"), None)
        record.update({"advisories": len(advisories), "done": done and done.get("reason")})
        self.stats["advisories"] += len(advisories)
        if advisories and self.choose != LEAST_FUEL:
            advisories = self.chosen(events, w0, advisories, record)
        for emit_s, adv in advisories:
            self.check_times(adv, emit_s, body.get("state_time"), w0)
        if not advisories:
            self.stats["errors"].append(f"t={now:.0f}s {cid}: no advisory ({done})")
            self.cooldown[frozenset(cluster)] = now + 30.0
            return
        final = advisories[-1][1]
        vertical = sum(1 for a in final["aircraft"] for o in a["orders"] if o["kind"] in VERTICAL_KINDS)
        self.stats["vertical_advised"] += vertical
        record.update({"extra_fuel_kg": final.get("extra_fuel_kg"), "separated": final.get("separated"),
                       "vertical_orders": vertical,
                       "min_separation_nm": final.get("min_separation_nm"),
                       "min_separation_flown_nm": final.get("min_separation_flown_nm"),
                       "solver": final.get("solver"), "assumptions": final.get("assumptions")})
        if not final.get("separated", True):
            self.stats["best_effort"] += 1
        if why != "conflict" and old is not None:
            record["changed_orders"] = self.changed_orders(old, final, now, now)
            self.stats["changed_orders"] += record["changed_orders"]
        if why == "drift" and old is not None:
            # The successor of a plan re-posted for drift waits as long before its own.
            self.replanned[cid] = self.replanned.get(old.id, now)
        for plan in touched:
            plan.alive = False
            self.plans.pop(plan.id, None)
        last_t = max([o["t_s"] for _, adv in advisories for a in adv["aircraft"] for o in a["orders"]] or [0.0])
        tcpa = max([0.0] + [float(t) for t in getattr(bs.traf.cd, "tcpa", [])[:len(bs.traf.cd.confpairs)]])
        cover = now + max(last_t + self.max_late_s, min(tcpa, 600.0)) + 60.0
        plan = Plan(cid, now, w0, body, cluster, names, nominal, advisories, cover)
        self.plans[cid] = plan
        for emit_s, adv in advisories:
            self.schedule(now + emit_s, lambda p=plan, a=adv, e=emit_s: self.activate(p, a, e))
        self.say(f"t={now:.1f}s {cid}: {', '.join(cluster)}; {len(advisories)} advisories in "
                 f"{record['solve_wall_s']} s, extra {final.get('extra_fuel_kg', 0):.1f} kg, "
                 f"min {final.get('min_separation_nm')} NM, done {done and done.get('reason')}")

    def chosen(self, events, w0, advisories, record):
        """The plan flown for `choose`: the `alternative` events of that label, each as the
        advisory it carries, keyed by its `alternative_seq` (the advisory inside carries no
        `seq` of its own), at the time it was received; the least-fuel advisories when the
        stream carried none of that label (counted)."""
        alternatives = [(w - w0, dict(data["advisory"], seq=data["alternative_seq"], label=data["label"]))
                        for w, name, data in events if name == "alternative" and data.get("label") == self.choose]
        record["alternatives"] = sum(1 for _, name, _ in events if name == "alternative")
        record["chosen"] = len(alternatives)
        if not alternatives:
            self.stats["choice_fallbacks"] += 1
            record["flown"] = LEAST_FUEL
            return advisories
        self.stats["choice_flown"] += 1
        record["flown"] = self.choose
        # Whether the label's last plan is the least-fuel plan itself (same orders, same times).
        record["same_as_least_fuel"] = plan_key(alternatives[-1][1]) == plan_key(advisories[-1][1])
        return alternatives

    @staticmethod
    def changed_orders(old, new_adv, now, new_t0):
        """How many orders a re-plan changed: the new advisory's orders that the superseded
        plan's current advisory did not hold (same aircraft and text, within 15 s), plus that
        plan's orders still to come that the new one dropped."""
        cur = next((a for _, a in old.advisories if a["seq"] == old.current), None)
        pending = [] if cur is None else [
            (a["callsign"], old.t0 + o["t_s"], o["text"]) for a in cur["aircraft"] for o in a["orders"]
            if old.t0 + o["t_s"] > now]
        fresh = [(a["callsign"], new_t0 + o["t_s"], o["text"]) for a in new_adv["aircraft"] for o in a["orders"]]

        def held(x, pool):
            return any(x[0] == y[0] and x[2] == y[2] and abs(x[1] - y[1]) <= 15.0 for y in pool)

        return sum(not held(f, pending) for f in fresh) + sum(not held(q, fresh) for q in pending)

    def check_times(self, adv, emit_s, state_time, w0):
        """Counts the orders of one advisory event timed before its emission + reaction_s;
        with API v2 also checks its wire: `assumptions` on the advisory, `at` on every order,
        `at` = `state_time` + `t_s`."""
        if self.service.api == "v2" and "assumptions" not in adv:
            self.wire_error(f"advisory {adv.get('seq')} has no assumptions (API v2)")
        for a in adv["aircraft"]:
            for o in a["orders"]:
                self.stats["orders_checked"] += 1
                t_s = o["t_s"]
                if self.service.api == "v2" and "at" not in o:
                    self.wire_error(f"{a['callsign']} order {o['text']!r} has no `at` (API v2)")
                if "at" in o and state_time:
                    at_s = parse_rfc3339(o["at"]) - w0
                    if abs(at_s - t_s) > 0.002:
                        self.wire_error(f"{a['callsign']} order at {o['at']} is not state_time + {t_s} s")
                    t_s = at_s
                lead_s = t_s - emit_s - self.reaction_s
                self.stats["min_lead_s"] = min(self.stats["min_lead_s"], lead_s)
                if lead_s < -DELIVERY_S:
                    self.stats["orders_in_past"] += 1

    def wire_error(self, text):
        self.stats["wire_errors"] += 1
        self.stats["errors"].append(text)

    # ------------------------------------------------------------------ orders as flown
    def activate(self, plan, adv, emit_s):
        """The advisory becomes the plan: orders already due are issued now, the others at
        their times; an aircraft whose orders so far differ from the new plan's is put back
        on the new plan's state (or on its route) at once."""
        if not plan.alive:
            return
        plan.current = adv["seq"]
        now = bs.sim.simt
        for a in adv["aircraft"]:
            acid = a["callsign"]
            if acid not in plan.members or bs.traf.id2idx(acid) < 0:
                continue
            orders = sorted(a["orders"], key=lambda o: o["t_s"])
            due = [o for o in orders if plan.t0 + o["t_s"] + self.delay_s(plan, acid, o) <= now]
            issued = plan.issued[acid]
            if [(o["t_s"], o["text"]) for o in due] != issued:
                if not due:
                    if issued:
                        self.restore(plan, acid)
                else:
                    for o in due:
                        self.issue(plan, acid, o, late=True)
                plan.issued[acid] = [(o["t_s"], o["text"]) for o in due]
            for o in orders[len(due):]:
                self.schedule(plan.t0 + o["t_s"] + self.delay_s(plan, acid, o),
                              lambda p=plan, s=adv["seq"], ac=acid, order=o: self.issue_if_current(p, s, ac, order))

    def issue_if_current(self, plan, seq, acid, order):
        if plan.alive and plan.current == seq and bs.traf.id2idx(acid) >= 0:
            self.issue(plan, acid, order, late=False)
            plan.issued[acid].append((order["t_s"], order["text"]))

    def restore(self, plan, acid):
        names = list(plan.names[acid].values())
        i = bs.traf.id2idx(acid)
        cmds = [f"DIRECT {acid} {names[0]}", f"SPD {acid} {self.speed_arg(i, {'speed_kt': plan.nominal_spd[acid]})}"]
        # Back to the level it had (or was cleared to) at the request, if a level order moved it.
        state = next(a for a in plan.request["aircraft"] if a["callsign"] == acid)
        level_ft = state.get("cleared_level_ft", state["altitude_ft"])
        if abs(float(bs.traf.selalt[i] / FT_M) - level_ft) > 1.0:
            rate = state.get("vertical_rate_fpm")
            cmds.append(f"ALT {acid} {level_ft:.0f}" + (f" {rate:.0f}" if rate else ""))
        self.send(acid, cmds, {"text": "restore route and speed", "t_s": None}, plan, late=True)

    def issue(self, plan, acid, order, late):
        cmds = self.commands(plan, acid, order)
        self.send(acid, cmds, order, plan, late)

    def send(self, acid, cmds, order, plan, late):
        for cmd in cmds:
            stack.stack(cmd)
        drawn = None if order["t_s"] is None else round(self.delay_s(plan, acid, order), 2)
        self.stats["orders"].append({"t_sim": bs.sim.simt, "acid": acid, "commands": cmds, "text": order["text"],
                                     "kind": order.get("kind"), "t_s": order["t_s"], "plan": plan.id, "late": late,
                                     "delay_s": drawn})
        t_txt = "" if order["t_s"] is None else f" (T+{order['t_s']:.0f}s)"
        self.say(f"t={bs.sim.simt:.1f}s {order['text']}{t_txt}{' LATE' if late else ''} -> {'; '.join(cmds)}")

    def say(self, text):
        stack.echo(f"LUMBERJACK {text}")
        if self.verbose:
            print(f"lumberjack-plugin: {text}", flush=True)

    def commands(self, plan, acid, order):
        i = bs.traf.id2idx(acid)
        kind = order["kind"]
        cmds = []
        if kind in ("turn", "turn_and_speed"):
            heading = self.heading(plan, acid, order)
            if heading is not None:
                cmds.append(f"HDG {acid} {heading % 360.0:.1f}")
        # A `direct` may carry the speed to resume ("PROCEED DIRECT TOP, SPEED 450 KNOTS").
        if kind in ("speed", "turn_and_speed", "direct") and order.get("speed_kt") is not None:
            cmds.append(f"SPD {acid} {self.speed_arg(i, order)}")
        if kind == "direct" and order.get("waypoint"):
            wp = self.waypoint(plan, acid, order["waypoint"])
            if wp in bs.traf.ap.route[i].wpname:
                cmds.append(f"DIRECT {acid} {wp}")
            elif order.get("heading_deg") is not None:  # an exit ahead that BlueSky's route lacks
                cmds.append(f"HDG {acid} {order['heading_deg'] % 360.0:.1f}")
        level_ft = order.get("level_ft", order.get("altitude_ft"))
        if kind in VERTICAL_KINDS and level_ft is not None and order.get("vertical_rate_fpm"):
            # BlueSky's ALT takes the altitude in ft and the vertical speed in ft/min, signed
            # (its autopilot drops a rate of the wrong sign for its own default).
            rate = abs(float(order["vertical_rate_fpm"])) * (1.0 if kind == "climb" else -1.0)
            rate *= self.rate_factor.get(acid, 1.0)
            cmds.append(f"ALT {acid} {float(level_ft):.0f} {rate:.0f}")
        elif level_ft is not None:
            cmds.append(f"ALT {acid} {float(level_ft):.0f}")
        return cmds

    def heading(self, plan, acid, order):
        """The true heading to fly for a turn order. An advisory with `assumptions` (API v2)
        gives true headings: `heading_deg` as it is. Without (v1), the service's headings are
        those of its local plane, whose north is not true north away from its centre
        (README.md): with `turns` `true` (the default) the order's `heading_deg` is turned by
        the difference between the true bearing of the planned segment that starts with the
        order (its breakpoints' lat/lon) and that segment's `track_deg`; `absolute` flies
        `heading_deg` as it is."""
        heading = order.get("heading_deg")
        adv = next((a for _, a in plan.advisories if a["seq"] == plan.current), None)
        if heading is None or self.turns != "true" or adv is None or "assumptions" in adv:
            return heading
        mine = next((a for a in adv["aircraft"] if a["callsign"] == acid), None)
        pts = mine["trajectory"] if mine else []
        after = [k for k, p in enumerate(pts) if p["t_s"] >= order["t_s"] - 0.5]
        k = after[0] if after else len(pts) - 1
        if k + 1 >= len(pts) or "lat_deg" not in pts[k]:
            return heading
        offset = (true_bearing_deg(pts[k], pts[k + 1]) - pts[k]["track_deg"] + 180.0) % 360.0 - 180.0
        return heading + offset if abs(offset) < 5.0 else heading

    @staticmethod
    def speed_arg(i, order):
        """The SPD argument: the order's Mach or IAS when it gives one (API v2), else its
        true airspeed converted at the aircraft's altitude (ISA, BlueSky's atmosphere)."""
        alt_m = float(bs.traf.alt[i])
        for key in ("mach", "speed_mach"):
            if order.get(key) is not None:
                return f"M{float(order[key]):.3f}".replace("M0.", "M.")
        for key in ("ias_kt", "cas_kt", "speed_ias_kt"):
            if order.get(key) is not None:
                return f"{float(order[key]):.1f}"
        tas_ms = float(order["speed_kt"]) * KT_MS
        if alt_m >= MACH_FROM_FT * FT_M:
            return f"M{float(aero.vtas2mach(tas_ms, alt_m)):.4f}".replace("M0.", "M.")
        return f"{float(aero.vtas2cas(tas_ms, alt_m)) / KT_MS:.1f}"

    @staticmethod
    def waypoint(plan, acid, name):
        names = plan.names[acid]
        if name.upper() in names:
            return names[name.upper()]
        ordered = list(names.values())
        if name.upper() == "EXIT":
            return ordered[-1]
        if name.upper().startswith("WP") and name[2:].isdigit():
            return ordered[min(int(name[2:]) - 1, len(ordered) - 1)]
        return name
