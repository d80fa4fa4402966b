"""How far BlueSky flies an aircraft off its plan through a level change with a speed held
above the crossover (issue 23, "Plans that hold as flown"): the E190 of the issue, at FL340
and M.78, told `REDUCE SPEED TO MACH .76` at T+30 and `CLIMB TO FL360` at T+60, flown by
BlueSky 1.1.1 (OpenAP envelope, no noise, no wind) as the closed loop gives the orders
(SPD as the Mach number of the ordered true airspeed, ALT at the order's rate), against
the service's plan of the same orders (`POST /v1/probe`, its `flown` breakpoints). Prints the
along-track distance between the two (BlueSky's distance from the start less the plan's)
and their true airspeeds, every 60 s, and the largest gap, as JSON on the last line.

    target/closed-loop-venv/bin/python clients/bluesky/mach_drift.py --url http://127.0.0.1:8080
"""

import argparse
import json
import math
import pathlib
import sys
import tempfile
import urllib.request

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

LAT, LON0 = 47.0, 6.0
EXIT_NM = 150.0
FT_M, KT_MS = 0.3048, 1852.0 / 3600.0
ALT_FT, LEVEL_FT = 34_000.0, 36_000.0
MACH0, MACH1 = 0.78, 0.76
T_SPEED, T_CLIMB, T_DIRECT = 30.0, 60.0, 800.0


def tas_of_mach_kt(mach, alt_ft):
    """ISA below the tropopause, as the service's `isa` has it."""
    t = 288.15 - 0.0065 * min(alt_ft * FT_M, 11_000.0)
    return mach * math.sqrt(1.4 * 287.05287 * t) * 3600.0 / 1852.0


def exit_lon():
    return LON0 + EXIT_NM / (60.0 * math.cos(math.radians(LAT)))


def probe(url):
    conflict = {
        "separation_nm": 5.0, "vertical_separation_ft": 1000, "deadline_s": 2,
        "reaction_s": None, "execution_delay_s": 0, "bank_deg": None,
        "vertical_orders": True, "levels": {"min_ft": 30000, "max_ft": 36000, "semicircular": False},
        "aircraft": [{
            "callsign": "KLM22", "type": "E190",
            "position": {"lat_deg": LAT, "lon_deg": LON0}, "altitude_ft": ALT_FT,
            "speed_kt": tas_of_mach_kt(MACH0, ALT_FT), "track_deg": 90.0,
            "exit": {"lat_deg": LAT, "lon_deg": exit_lon()},
        }],
    }
    orders = [
        {"t_s": T_SPEED, "kind": "speed", "speed_kt": tas_of_mach_kt(MACH1, ALT_FT)},
        {"t_s": T_CLIMB, "kind": "climb", "level_ft": LEVEL_FT},
        {"t_s": T_DIRECT, "kind": "direct", "speed_kt": tas_of_mach_kt(MACH1, LEVEL_FT)},
    ]
    body = json.dumps({"conflict": conflict, "orders": [{"callsign": "KLM22", "orders": orders}]}).encode()
    req = urllib.request.Request(f"{url}/v1/probe", data=body, headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(req, timeout=30) as r:
        answer = json.load(r)
    mine = answer["flown"]["aircraft"][0]
    return mine["trajectory"], mine["orders"]


def plan_state(points, t):
    """Distance from the start (NM) and true airspeed (kt) at `t` by the motion rule: the
    airspeed linear between points, the heading held (no wind: the distance is the airspeed's
    integral, the path straight)."""
    s = 0.0
    for a, b in zip(points, points[1:]):
        t0, t1 = a["t_s"], b["t_s"]
        if t1 <= t0:
            continue
        acc = (b["speed_kt"] - a["speed_kt"]) / (t1 - t0)
        dt = min(t, t1) - t0
        if dt <= 0:
            break
        s += (a["speed_kt"] * dt + 0.5 * acc * dt * dt) / 3600.0
        if t <= t1:
            return s, a["speed_kt"] + acc * dt
    last = points[-1]
    return s + last["speed_kt"] * (t - last["t_s"]) / 3600.0, last["speed_kt"]


def fly(points, orders):
    from closed_loop import settings_file
    import bluesky as bs
    from bluesky.tools import aero, geo

    work = pathlib.Path(tempfile.mkdtemp(prefix="mach-drift-"))
    for sub in ("scenario", "output", "cache", "plugins"):
        (work / sub).mkdir(exist_ok=True)
    bs.init(mode="sim", detached=True, workdir=str(work), configfile=str(settings_file(work)))
    for cmd in ("DT 0.05", f"DEFWPT DRIFTX {LAT} {exit_lon():.6f}",
                f"CRE KLM22 E190 {LAT} {LON0} 90 FL{ALT_FT / 100:.0f} M{MACH0:.2f}".replace("M0.", "M."),
                "ADDWPT KLM22 DRIFTX", "LNAV KLM22 ON"):
        bs.stack.stack(cmd)
    bs.sim.step()
    climb = next(o for o in orders if o["kind"] == "climb")
    speed = next(o for o in orders if o["kind"] == "speed")
    given = set()
    rows, worst = [], 0.0
    while bs.sim.simt < T_DIRECT:
        t = bs.sim.simt
        i = bs.traf.id2idx("KLM22")
        if t >= speed["t_s"] and "speed" not in given:
            # As the closed loop's `speed_arg`: the Mach of the ordered TAS where it is flown.
            m = float(aero.vtas2mach(speed["speed_kt"] * KT_MS, float(bs.traf.alt[i])))
            bs.stack.stack(f"SPD KLM22 M{m:.4f}".replace("M0.", "M."))
            given.add("speed")
        if t >= climb["t_s"] and "climb" not in given:
            bs.stack.stack(f"ALT KLM22 {climb['level_ft']:.0f} {abs(climb['vertical_rate_fpm']):.0f}")
            given.add("climb")
        bs.sim.step()
        t = bs.sim.simt
        i = bs.traf.id2idx("KLM22")
        _, dist_nm = geo.qdrdist(LAT, LON0, float(bs.traf.lat[i]), float(bs.traf.lon[i]))
        s_plan, v_plan = plan_state(points, t)
        gap = float(dist_nm) - s_plan
        worst = max(worst, abs(gap))
        if abs(t / 60.0 - round(t / 60.0)) < 1e-6 and t > 0:
            rows.append({"t_s": round(t), "gap_nm": round(gap, 3), "tas_bluesky_kt": round(float(bs.traf.tas[i]) / KT_MS, 1),
                         "tas_plan_kt": round(v_plan, 1), "alt_ft": round(float(bs.traf.alt[i]) / FT_M)})
    return rows, worst


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--url", default="http://127.0.0.1:8080")
    args = ap.parse_args()
    points, orders = probe(args.url)
    rows, worst = fly(points, orders)
    for r in rows:
        print(r)
    print(json.dumps({"worst_gap_nm": round(worst, 3), "gap_at_end_nm": rows[-1]["gap_nm"] if rows else None,
                      "orders": [o["text"] for o in orders]}))


if __name__ == "__main__":
    main()
