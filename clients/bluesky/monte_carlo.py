#!/usr/bin/env python3
"""The closed loop's Monte Carlo (issue 23): seeded BlueSky runs where the world differs from
the picture the requests give, lumberjack, BlueSky's MVP and no resolution side by side on the
same seed; and the table of them.

  monte_carlo.py run --seeds 1-200 --url http://127.0.0.1:8080 --out-dir DIR --workdir WORK [--methods ...]
  monte_carlo.py table DIR --out docs/closed-loop.md [--require-inside]

`run` flies each seed in one BlueSky (several processes share the seeds: each takes the next one
no other has claimed, a file in DIR/claims): the seed's scenario (`scenario_of`) three times,
each with the same world (`draw_world`): BlueSky's `NOISE ON` (its turbulence and ADS-B
noise; the plugin reads positions and altitudes from the ADS-B model), an actual wind that is
not the one the requests state, each lumberjack order executed late by a delay drawn in
[0, L] with L drawn per run, each aircraft's climbs and descents flown at a fraction of the
ordered rate, BlueSky's OpenAP envelope on (as always). A seed is *inside the assumptions* when
every order's delay is within the requests' `execution_delay_s` (10 s), the actual wind is the
stated one and every rate is the ordered one; a third of the seeds are drawn inside (wind
error 0, L up to 9.5 s, rates 100 %), the others over the whole ranges (wind up to 20 kt and 20
degrees off, L up to 20 s, rates 70 to 100 %). A result already in DIR is not flown again.
MVP acts on BlueSky's own states at once: the delays and rates are the plugin's, so they apply
to lumberjack alone; the noise and the wind apply to all three.

`table` writes the summary between `<!-- monte-carlo -->` markers: per method, inside and
outside the assumptions, losses per flight hour, their closest approach, orders per aircraft,
re-plans per flight hour, extra fuel against the no-resolution run of the same seed; with
`--require-inside` it exits 1 when a lumberjack run inside the assumptions lost separation,
failed a request or left an aircraft short of its exit.
"""

import argparse
import json
import math
import os
import pathlib
import random
import re
import statistics
import sys
import time
import traceback

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE / "scenarios"))

import closed_loop  # noqa: E402
import make  # noqa: E402

METHODS = ("lumberjack", "mvp", "none")
EXECUTION_DELAY_S = 10.0  # what every request states (lumberjack_plugin.py)
INSIDE_SHARE = 1.0 / 3.0
INSIDE_DELAY_MAX_S = 9.5  # below the stated 10 s by more than a time step
DELAY_MAX_S = 20.0
WIND_ERROR_KT = 20.0
WIND_ERROR_DEG = 20.0
RATE_RANGE = (0.7, 1.0)
# NOISE ON's turbulence moves a level aircraft by about 0.3 ft a step, which would make pairs
# kept exactly 1,000 ft apart flicker in and out of "vertically too close": they count as
# separated down to 990 ft (closed_loop.Metrics).
VERTICAL_TOLERANCE_FT = 10.0
# The scenarios, one per seed in turn: the small ones, the Roundabout, the level changes, a
# dense sector (seeded by the run's seed, make.py) and the sector hour. The sectors cost about
# ten times a small scenario: one each in every twelve seeds.
CYCLE = ["crossing", "head-on", "four-way", "climb-crossing", "roundabout-8", "dense-sector",
         "vertical-head-on", "vertical-crossing", "vertical-crossing-pair", "crossing", "four-way",
         "sector-hour"]


def parse_seeds(text):
    seeds = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        seeds += list(range(int(lo), int(hi or lo) + 1))
    return seeds


def scenario_of(seed, workdir):
    """The .scn flown for `seed`: CYCLE[seed mod len], a dense sector generated from the seed."""
    name = CYCLE[seed % len(CYCLE)]
    if name == "dense-sector":
        return make.dense_sector(seed).write(f"dense-sector-{seed}", workdir)
    return HERE / "scenarios" / f"{name}.scn"


def scenario_wind(scn):
    """The wind a scenario sets (its `WIND lat lon dir spd` line), which is then the forecast."""
    m = re.search(r">WIND\s+\S+\s+\S+\s+([\d.]+)\s+([\d.]+)\s*$", scn.read_text(), re.M)
    return {"from_deg": float(m[1]), "speed_kt": float(m[2])} if m else None


def draw_world(seed, scn, dt_s):
    """The seed's world: the wind the requests state and the actual one, the bound of the
    pilots' delays, each aircraft's rate factor."""
    rng = random.Random(seed)
    inside = rng.random() < INSIDE_SHARE
    forecast = scenario_wind(scn) or {"from_deg": round(rng.uniform(0.0, 360.0), 1),
                                      "speed_kt": round(rng.uniform(0.0, 40.0), 1)}
    callsigns = sorted(re.findall(r">\s*CRE\s+(\S+)", scn.read_text()))
    if inside:
        actual, delay_max_s = dict(forecast), rng.uniform(0.0, INSIDE_DELAY_MAX_S)
        factors = {c: 1.0 for c in callsigns}
    else:
        d_kt, d_deg = rng.uniform(-WIND_ERROR_KT, WIND_ERROR_KT), rng.uniform(-WIND_ERROR_DEG, WIND_ERROR_DEG)
        actual = {"from_deg": round((forecast["from_deg"] + d_deg) % 360.0, 1),
                  "speed_kt": round(max(0.0, forecast["speed_kt"] + d_kt), 1)}
        delay_max_s = rng.uniform(0.0, DELAY_MAX_S)
        factors = {c: round(rng.uniform(*RATE_RANGE), 3) for c in callsigns}
    return {"seed": seed, "dt_s": dt_s, "vertical_tolerance_ft": VERTICAL_TOLERANCE_FT,
            "drawn_inside": inside, "forecast_wind": forecast,
            "actual_wind": actual, "delay_max_s": round(delay_max_s, 2), "rate_factor": factors}


def wind_error_kt(world):
    """The vector difference between the actual wind and the stated one, kt."""
    def vec(w):
        a = math.radians(w["from_deg"])
        return -math.sin(a) * w["speed_kt"], -math.cos(a) * w["speed_kt"]

    (ax, ay), (fx, fy) = vec(world["actual_wind"]), vec(world["forecast_wind"])
    return math.hypot(ax - fx, ay - fy)


def inside(result):
    """Whether a run stayed inside the requests' assumptions: no order later than
    `execution_delay_s`, the stated wind, every level change at the ordered rate (a
    lumberjack run's own draws; MVP and no resolution are judged by the seed's wind and
    draws, which they share)."""
    world = result["world"]
    if wind_error_kt(world) > 0.05:
        return False
    if any(f < 1.0 for f in world["rate_factor"].values()):
        return False
    return world["delay_max_s"] <= EXECUTION_DELAY_S


def result_path(out_dir, seed, method):
    return pathlib.Path(out_dir) / f"seed-{seed:04d}-{method}.json"


def run(args):
    out_dir = pathlib.Path(args.out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    workdir = pathlib.Path(args.workdir).resolve()
    (workdir / "scenario").mkdir(parents=True, exist_ok=True)
    seeds = parse_seeds(args.seeds)
    methods = args.methods.split(",")
    claims = out_dir / "claims"
    claims.mkdir(exist_ok=True)
    real_stdout = sys.stdout
    sys.stdout = open(os.devnull, "w")  # BlueSky prints its start-up and every echo
    fly_args = argparse.Namespace(url=args.url, api="auto", deadline_s=args.deadline_s, verbose=False,
                                  turns="true", max_after_s=args.max_after_s)
    try:
        bs, plugin = closed_loop.start_bluesky(workdir)
        if args.replan_nm is not None:
            plugin.replan_nm = args.replan_nm
        failed = 0
        for seed in seeds:
            if all(result_path(out_dir, seed, m).exists() for m in methods):
                continue
            try:
                os.close(os.open(claims / f"{seed:04d}", os.O_CREAT | os.O_EXCL | os.O_WRONLY))
            except FileExistsError:
                continue
            scn = scenario_of(seed, workdir / "scenario")
            world = dict(draw_world(seed, scn, args.dt_s), replan_nm=plugin.replan_nm)
            for method in methods:
                path = result_path(out_dir, seed, method)
                if path.exists():
                    continue
                wall0 = time.time()
                try:
                    result = closed_loop.fly(bs, plugin, scn, method, 0.0, fly_args, world=world)
                except Exception:  # one broken flight must not end a batch of hundreds; it is listed
                    failed += 1
                    print(f"monte-carlo: seed {seed} {method} failed:\n{traceback.format_exc()}", file=sys.stderr,
                          flush=True)
                    break
                result["seed"] = seed
                result["world"] = world
                result["scenario"] = CYCLE[seed % len(CYCLE)]  # a dense sector's file is named by its seed
                if method == "lumberjack":
                    drawn = [o["delay_s"] for o in plugin.stats["orders"] if o.get("delay_s") is not None]
                    result["lumberjack"]["max_delay_s"] = max(drawn, default=0.0)
                path.write_text(json.dumps(result, indent=1))
                print(f"monte-carlo: seed {seed} {result['scenario']} {method}: {len(result['losses'])} losses, "
                      f"min {result['min_separation_nm']} NM, "
                      f"{time.time() - wall0:.0f} s wall", file=real_stdout, flush=True)
    finally:
        sys.stdout = real_stdout
    return 1 if failed else 0


# ------------------------------------------------------------------------------------ table
def extra_fuel(r, base, key):
    """Extra fuel (kg) of a run against the no-resolution run of its seed, over the aircraft
    both flew to their exit."""
    common = set(r[key]) & set(base[key])
    return sum(r[key][a] - base[key][a] for a in common)


def load(out_dir):
    runs = {}
    for p in sorted(pathlib.Path(out_dir).glob("seed-*.json")):
        r = json.loads(p.read_text())
        runs.setdefault(r["seed"], {})[r["method"]] = r
    # The seeds flown every way the directory holds (all three in the full run, lumberjack
    # alone in the slow tier's sample): a seed still being flown is left out, so that every
    # method is counted on the same seeds.
    methods = {k for m in runs.values() for k in m}
    return {s: m for s, m in runs.items() if "lumberjack" in m and methods <= set(m)}


def summary(runs):
    """Per (method, inside/outside/all): the figures of the table."""
    rows = {}
    for group in ("inside", "outside", "all"):
        for method in METHODS:
            sel = [m[method] for m in runs.values()
                   if method in m and (group == "all" or (group == "inside") == inside(m["lumberjack"]))]
            if not sel:
                continue
            hours = sum(r["flight_h"] for r in sel)
            losses = [x["min_nm"] for r in sel for x in r["losses"]]
            closest = [r["min_separation_nm"] for r in sel if r["min_separation_nm"] is not None]
            aircraft = sum(len(r["fuel_kg"]) for r in sel)
            orders = sum(sum(r["orders"].values()) for r in sel)
            base = {r["seed"]: runs[r["seed"]].get("none") for r in sel}
            fuel = [extra_fuel(r, base[r["seed"]], "fuel_kg") / max(len(r["fuel_kg"]), 1)
                    for r in sel if base[r["seed"]]]
            fuel_bs = [extra_fuel(r, base[r["seed"]], "fuel_bluesky_kg") / max(len(r["fuel_kg"]), 1)
                       for r in sel if base[r["seed"]]]
            lj = [r["lumberjack"] for r in sel if "lumberjack" in r]
            rows[(method, group)] = {
                "runs": len(sel), "flight_h": hours, "losses": len(losses),
                "runs_with_loss": sum(1 for r in sel if r["losses"]),
                "per_h": len(losses) / hours if hours else 0.0,
                "worst_nm": min(losses, default=None), "median_loss_nm": statistics.median(losses) if losses else None,
                "min_closest_nm": min(closest, default=None),
                "orders_per_ac": orders / max(aircraft, 1),
                # Re-plans: the requests made for an aircraft off its plan (`why`), not the
                # checks that found one (a cluster is asked once per its cooldown).
                "replans_per_h": sum(1 for x in lj for q in x["requests"] if q.get("why") in ("off-plan", "drift"))
                / hours if lj and hours else None,
                "changed_orders": sum(x.get("changed_orders", 0) for x in lj) if lj else None,
                "failed": sum(x["failed_requests"] + len(r["not_exited"]) for x, r in zip(lj, sel)) if lj else None,
                "fuel_kg": statistics.mean(fuel) if fuel else None,
                "fuel_bs_kg": statistics.mean(fuel_bs) if fuel_bs else None}
    return rows


def fmt(value, spec, none="-"):
    return none if value is None else format(value, spec)


def markdown(runs, rows, command):
    seeds = sorted(runs)
    n_in = sum(1 for m in runs.values() if inside(m["lumberjack"]))
    flights = sum(len(m) for m in runs.values())
    head = (f"{len(seeds)} seeds ({seeds[0]}-{seeds[-1]}{'' if len(seeds) == seeds[-1] - seeds[0] + 1 else ', with gaps'}), "
            f"{flights} BlueSky runs, {n_in} seeds inside the assumptions. "
            f"Written {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} by `{command}`.\n\n")
    cols = ["runs", "method", "runs (flight hours)", "losses (runs with one)", "losses per flight hour",
            "closest approach in a loss, worst / median (NM)", "smallest separation within 1,000 ft (NM)",
            "orders per aircraft", "re-plans per flight hour (orders changed)",
            "extra fuel per aircraft, OpenAP / BlueSky (kg)"]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    label = {"lumberjack": "lumberjack", "mvp": "BlueSky MVP", "none": "no resolution"}
    for group in ("inside", "outside", "all"):
        for method in METHODS:
            r = rows.get((method, group))
            if r is None:
                continue
            losses = f"**{r['losses']}** ({r['runs_with_loss']})" if r["losses"] and method != "none" else \
                f"{r['losses']} ({r['runs_with_loss']})"
            replans = "-" if r["replans_per_h"] is None else f"{r['replans_per_h']:.2f} ({r['changed_orders']})"
            lines.append("| " + " | ".join([
                {"inside": "inside the assumptions", "outside": "outside", "all": "all"}[group], label[method],
                f"{r['runs']} ({r['flight_h']:.1f})", losses, f"{r['per_h']:.3f}",
                f"{fmt(r['worst_nm'], '.3f')} / {fmt(r['median_loss_nm'], '.3f')}", fmt(r["min_closest_nm"], ".3f"),
                f"{r['orders_per_ac']:.2f}", replans,
                f"{fmt(r['fuel_kg'], '+.1f')} / {fmt(r['fuel_bs_kg'], '+.1f')}"]) + " |")
    by_scn = {}
    for m in runs.values():
        by_scn.setdefault(m["lumberjack"]["scenario"], []).append(m)
    lines += ["", "| scenario | seeds (inside) | lumberjack losses (inside) | MVP losses | no-resolution losses |",
              "|---|---|---|---|---|"]
    for name in sorted(by_scn):
        ms = by_scn[name]
        ins = [m for m in ms if inside(m["lumberjack"])]
        lines.append(f"| {name} | {len(ms)} ({len(ins)}) | "
                     f"{sum(len(m['lumberjack']['losses']) for m in ms)} ({sum(len(m['lumberjack']['losses']) for m in ins)}) | "
                     f"{sum(len(m['mvp']['losses']) for m in ms if 'mvp' in m)} | "
                     f"{sum(len(m['none']['losses']) for m in ms if 'none' in m)} |")
    missed = [m["lumberjack"] for m in runs.values() if m["lumberjack"]["losses"]]
    if missed:
        lines += ["", "The lumberjack runs that lost separation:", ""]
        for r in sorted(missed, key=lambda r: r["seed"]):
            w = r["world"]
            worst = min(r["losses"], key=lambda x: x["min_nm"])
            lines.append(f"- seed {r['seed']} ({r['scenario']}, {'inside' if inside(r) else 'outside'}): "
                         f"{len(r['losses'])} loss(es), worst {worst['min_nm']:.2f} NM ({'-'.join(worst['pair'])} at "
                         f"{worst['from_s']:.0f} s); wind error {wind_error_kt(w):.1f} kt, delays up to "
                         f"{r['lumberjack']['max_delay_s']:.1f} s, slowest rate {min(w['rate_factor'].values()):.0%}")
    return head + "\n".join(lines) + "\n"


def failures_inside(runs):
    out = []
    for m in runs.values():
        r = m["lumberjack"]
        if inside(r) and (r["losses"] or r["lumberjack"]["failed_requests"] or r["not_exited"]):
            out.append(f"seed {r['seed']} ({r['scenario']}): {len(r['losses'])} losses, "
                       f"{r['lumberjack']['failed_requests']} failed requests, {len(r['not_exited'])} short of the exit")
    return out


def table(args):
    runs = load(args.out_dir)
    if not runs:
        print(f"monte-carlo: no seed flown three ways in {args.out_dir}", file=sys.stderr)
        return 1
    rows = summary(runs)
    text = markdown(runs, rows, args.command)
    print(text)
    if args.out:
        doc = pathlib.Path(args.out)
        doc.write_text(closed_loop.replace_between(doc.read_text(), "monte-carlo", text))
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps(
            {f"{m}/{g}": r for (m, g), r in rows.items()}, indent=1))
    fails = failures_inside(runs)
    for f in fails:
        print(f"monte-carlo: {'FAIL ' if args.require_inside else ''}inside the assumptions: {f}")
    return 1 if fails and args.require_inside else 0


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("--seeds", required=True, help="e.g. 1-200 or 1,5,9-12")
    r.add_argument("--url", required=True)
    r.add_argument("--out-dir", required=True)
    r.add_argument("--workdir", required=True)
    r.add_argument("--methods", default=",".join(METHODS))
    r.add_argument("--deadline-s", type=float, default=2.0)
    r.add_argument("--dt-s", type=float, default=0.1, help="BlueSky's time step (s)")
    r.add_argument("--max-after-s", type=float, default=1800.0)
    r.add_argument("--replan-nm", type=float, help="the plugin's re-planning distance beyond the buffer (1.5 NM)")
    t = sub.add_parser("table")
    t.add_argument("out_dir")
    t.add_argument("--out")
    t.add_argument("--json")
    t.add_argument("--command", default="scripts/monte-carlo.sh")
    t.add_argument("--require-inside", action="store_true")
    args = p.parse_args()
    return run(args) if args.cmd == "run" else table(args)


if __name__ == "__main__":
    sys.exit(main())
