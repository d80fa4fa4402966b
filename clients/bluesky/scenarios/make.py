#!/usr/bin/env python3
"""Writes the closed-loop scenarios (BlueSky .scn files) of this directory.

  python3 clients/bluesky/scenarios/make.py     # rewrites every *.scn here, byte for byte

Every scenario is built in a local plane (NM, x east, y north) around CENTRE and written in
lat/lon, so that it is flown by BlueSky on its own earth model and sent to lumberjack as
lat/lon. Each aircraft gets a route of named waypoints (DEFWPT, so that a lumberjack
`PROCEED DIRECT <name>` maps to `DIRECT <acid> <name>`); its last waypoint is its sector exit.
Levels stay at or below FL360: with its default OpenAP model BlueSky caps A320, B77W and
E190 below FL370 (their ceilings, clients/bluesky/README.md), which would change the geometry.

Only the standard library is used; the sector hour is seeded (random.Random(SEED)).
"""

import json
import math
import pathlib
import random

CENTRE = (47.0, 8.0)  # lat, lon of the local plane's origin (deg)
NM_PER_DEG_LAT = 60.0
SEED = 12
HERE = pathlib.Path(__file__).resolve().parent


def latlon(x_nm, y_nm):
    lat0, lon0 = CENTRE
    lat = lat0 + y_nm / NM_PER_DEG_LAT
    lon = lon0 + x_nm / (NM_PER_DEG_LAT * math.cos(math.radians(lat0)))
    return lat, lon


def hms(t_s):
    t = int(round(t_s * 100))
    h, rest = divmod(t, 360000)
    m, rest = divmod(rest, 6000)
    s, cs = divmod(rest, 100)
    return f"{h:02d}:{m:02d}:{s:02d}.{cs:02d}"


class Scenario:
    def __init__(self, title):
        self.lines = [f"# {title}", "# written by clients/bluesky/scenarios/make.py; do not edit by hand"]
        self.wpts = {}
        self.defs = []

    def request(self, **fields):
        """Fields every lumberjack request of this scenario carries (closed_loop.py reads this
        comment line; BlueSky skips it): the vertical scenarios' `vertical_orders` and `levels`."""
        self.lines.append(f"# lumberjack request: {json.dumps(fields, sort_keys=True)}")

    def cmd(self, t_s, text):
        self.lines.append(f"{hms(t_s)}>{text}")

    def wpt(self, name, x_nm, y_nm):
        if name not in self.wpts:
            self.wpts[name] = (x_nm, y_nm)
            lat, lon = latlon(x_nm, y_nm)
            self.defs.append(f"{hms(0)}>DEFWPT {name} {lat:.5f} {lon:.5f}")
        return name

    def aircraft(self, t_s, acid, actype, start, route, fl, mach, climb_to_fl=None, vs_fpm=None):
        """start: (x, y) NM; route: [(name, x, y), ...] ending at the exit."""
        for name, x, y in route:
            self.wpt(name, x, y)
        x0, y0 = start
        hdg = math.degrees(math.atan2(route[0][1] - x0, route[0][2] - y0)) % 360
        lat, lon = latlon(x0, y0)
        self.cmd(t_s, f"CRE {acid} {actype} {lat:.5f} {lon:.5f} {hdg:.1f} FL{fl} M{mach:.3f}".replace("M0.", "M."))
        for name, _, _ in route:
            self.cmd(t_s, f"ADDWPT {acid} {name}")
        self.cmd(t_s, f"LNAV {acid} ON")
        if climb_to_fl is not None:
            self.cmd(t_s, f"ALT {acid} FL{climb_to_fl}")
            self.cmd(t_s, f"VS {acid} {vs_fpm}")

    def write(self, name, directory=HERE):
        # Waypoints first: an aircraft's ADDWPT needs them defined.
        lines = self.lines[:2] + self.defs + self.lines[2:]
        path = pathlib.Path(directory) / f"{name}.scn"
        path.write_text("\n".join(lines) + "\n")
        return path


def crossing():
    s = Scenario("90-degree crossing at FL350: A320 eastbound, B738 northbound, 1 NM apart at the crossing")
    s.aircraft(0, "AFR123", "A320", (-50, 0), [("CRSE1", 45, 0)], 350, 0.78)
    s.aircraft(0, "BAW456", "B738", (-1, -50), [("CRSN1", -1, 45)], 350, 0.78)
    return s


def head_on():
    s = Scenario("Head-on at FL350: A320 eastbound, A333 westbound on the same airway, 0.5 NM offset")
    s.aircraft(0, "AFR123", "A320", (-50, 0), [("HDOE1", 50, 0)], 350, 0.78)
    s.aircraft(0, "KLM789", "A333", (50, 0.5), [("HDOW1", -50, 0.5)], 350, 0.80)
    return s


def four_way():
    s = Scenario("Four-way at FL350: four aircraft converging on one point from N, E, S and W")
    legs = [("AFR123", "A320", 270), ("BAW456", "B738", 0), ("DLH9Y", "E190", 90), ("UAE77", "B77W", 180)]
    for k, (acid, actype, from_deg) in enumerate(legs):
        a = math.radians(from_deg)
        start = (50 * math.sin(a), 50 * math.cos(a))
        exit_ = (-45 * math.sin(a), -45 * math.cos(a))
        s.aircraft(0, acid, actype, start, [(f"FWX{k + 1}", *exit_)], 350, 0.78)
    return s


def roundabout():
    s = Scenario("8-aircraft Roundabout at FL350: eight aircraft on a 50 NM circle, each to the opposite point")
    types = ["A320", "B738", "A333", "E190", "B77W", "A320", "B738", "A333"]
    for k in range(8):
        a = math.radians(45 * k)
        start = (50 * math.sin(a), 50 * math.cos(a))
        exit_ = (-50 * math.sin(a), -50 * math.cos(a))
        s.aircraft(0, f"RBT{k + 1:02d}", types[k], start, [(f"RBX{k + 1}", *exit_)], 350, 0.78)
    return s


def climb_crossing():
    s = Scenario("A climber through a crossing: two at FL350 crossing, a B738 climbing FL290 to FL360 at 1,000 ft/min across both")
    s.aircraft(0, "AFR123", "A320", (-50, 0), [("CLE1", 45, 0)], 350, 0.78)
    s.aircraft(0, "BAW456", "A333", (0, -52), [("CLN1", 0, 45)], 350, 0.79)
    s.aircraft(0, "EZY12K", "B738", (38, -38), [("CLSW1", -35, 35)], 290, 0.76, climb_to_fl=360, vs_fpm=1000)
    return s


# The vertical scenarios' levels (issue 13): any 1,000 ft level from FL300 to FL360, as the
# bench's vertical variants (`scenario::vertical`: the tracks ignore the semicircular rule), and
# no higher than FL360, where BlueSky's A320, B77W and E190 stop (their `hmax`, README.md).
VERTICAL_LEVELS = {"min_ft": 30000, "max_ft": 36000, "semicircular": False}


def vertical_head_on():
    s = Scenario("Head-on at FL350 with level changes allowed: A320 eastbound, A333 westbound on the same airway, "
                 "0.5 NM offset")
    s.request(vertical_orders=True, levels=VERTICAL_LEVELS)
    s.aircraft(0, "AFR123", "A320", (-50, 0), [("VHOE1", 50, 0)], 350, 0.78)
    s.aircraft(0, "KLM789", "A333", (50, 0.5), [("VHOW1", -50, 0.5)], 350, 0.80)
    return s


def vertical_crossing_pair():
    """The crossing above with level changes allowed. lumberjack moves one aircraft a level
    away and back (in the build of docs/closed-loop.md: planned to level off 5.39 NM from the
    other, closing at 636 kt), the case where a level change executed late loses separation
    if the separation check does not model the delay."""
    s = Scenario("90-degree crossing at FL350 with level changes allowed: A320 eastbound, B738 northbound, "
                 "1 NM apart at the crossing")
    s.request(vertical_orders=True, levels=VERTICAL_LEVELS)
    s.aircraft(0, "AFR123", "A320", (-50, 0), [("VCRE1", 45, 0)], 350, 0.78)
    s.aircraft(0, "BAW456", "B738", (-1, -50), [("VCRN1", -1, 45)], 350, 0.78)
    return s


def vertical_crossing():
    """Two crossing flows over three adjacent levels, as the bench's vertical Crossing Flows
    (aircraft k on FL340 + 1,000 ft x (k mod 3), one of them climbing to the next level): pairs
    of an eastbound and a northbound aircraft meet at the crossing point on FL340, FL350 and
    FL360 a minute apart, and a B738 climbing FL310 to FL350 at 800 ft/min (through FL340 as
    the first pair is detected) crosses it on the diagonal just before the FL350 pair."""
    s = Scenario("Crossing flows over FL340, FL350, FL360 with a climber: three eastbound, three northbound "
                 "and a B738 climbing FL310 to FL350 across both")
    s.request(vertical_orders=True, levels=VERTICAL_LEVELS)
    flows = [("AFR11", "A320", "BAW21", "B738", 340), ("DLH12", "A333", "KLM22", "E190", 350),
             ("UAE13", "B77W", "EZY23", "A320", 360)]
    for k, (east, east_type, north, north_type, fl) in enumerate(flows):
        behind = 7.5 * k  # a minute apart at about 450 kt
        s.aircraft(0, east, east_type, (-50 - behind, 0), [(f"VCE{k + 1}", 45, 0)], fl, 0.78)
        s.aircraft(0, north, north_type, (1, -50 - behind), [(f"VCN{k + 1}", 1, 45)], fl, 0.78)
    s.aircraft(0, "RYR31", "B738", (40, -40), [("VCSW1", -35, 35)], 310, 0.78, climb_to_fl=350, vs_fpm=800)
    return s


# The sector hour's aircraft appear this far from the centre, 40 NM (about five minutes, BlueSky's
# look-ahead) before they enter the 70 NM sector, as traffic handed over by the next sector is
# known before it enters: created on the sector's edge, an aircraft could appear next to one
# leaving there, a loss that no resolution can prevent.
SECTOR_NM = 70.0
APPEAR_NM = 110.0


def sector(title, seed, count, window_s):
    """`count` aircraft through the 70 NM sector with wind 290/60 kt, appearing at seeded times
    over `window_s`, each from a seeded direction through one of its four inner points."""
    s = Scenario(title)
    rng = random.Random(seed)
    s.cmd(0, f"WIND {CENTRE[0]:.5f} {CENTRE[1]:.5f} 290 60")
    inner = {"ALPHA": (-15, 10), "BRAVO": (15, 10), "CHARL": (0, -15), "DELTA": (0, 0)}
    types = ["A320", "B738", "A333", "E190", "B77W", "A20N", "B739"]
    levels = [340, 350, 350, 360]
    times = sorted(rng.uniform(0, window_s) for _ in range(count))
    for k, t in enumerate(times):
        a_in = rng.uniform(0, 360)
        a_out = (a_in + 180 + rng.uniform(-60, 60)) % 360
        start = (APPEAR_NM * math.sin(math.radians(a_in)), APPEAR_NM * math.cos(math.radians(a_in)))
        exit_ = (SECTOR_NM * math.sin(math.radians(a_out)), SECTOR_NM * math.cos(math.radians(a_out)))
        via = rng.choice(sorted(inner))
        route = [(via, *inner[via]), (f"SX{k + 1:02d}", *exit_)]
        s.aircraft(t, f"SEC{k + 1:02d}", rng.choice(types), start, route, rng.choice(levels),
                   round(rng.uniform(0.74, 0.80), 3))
    return s


def sector_hour():
    return sector(f"A seeded sector hour (seed {SEED}): 30 aircraft through a 70 NM sector with wind 290/60 kt, "
                  f"each appearing {APPEAR_NM - SECTOR_NM:.0f} NM before its entry", SEED, 30, 3000)


def dense_sector(seed=SEED):
    """The sector hour's sector at more than twice its rate: 20 aircraft in 15 minutes (the
    Monte Carlo flies one of these per seed, monte_carlo.py)."""
    return sector(f"A seeded dense sector (seed {seed}): 20 aircraft in 15 minutes through a 70 NM sector with "
                  f"wind 290/60 kt, each appearing {APPEAR_NM - SECTOR_NM:.0f} NM before its entry", seed, 20, 900)


SCENARIOS = {
    "crossing": crossing,
    "head-on": head_on,
    "four-way": four_way,
    "roundabout-8": roundabout,
    "climb-crossing": climb_crossing,
    "sector-hour": sector_hour,
    "dense-sector": dense_sector,
    "vertical-head-on": vertical_head_on,
    "vertical-crossing": vertical_crossing,
    "vertical-crossing-pair": vertical_crossing_pair,
}

if __name__ == "__main__":
    for name, build in SCENARIOS.items():
        build().write(name)
