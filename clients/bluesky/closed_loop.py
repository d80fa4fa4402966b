#!/usr/bin/env python3
"""Flies a BlueSky scenario headless, with lumberjack, BlueSky's MVP or no resolution, and
measures it from BlueSky's own states; writes the closed-loop table.

  closed_loop.py run SCENARIO.scn --url http://127.0.0.1:8080 --out-dir DIR \\
      [--runs lumberjack:0,lumberjack:10,mvp,none] [--deadline-s 2] [--api auto|v1|v2]
  closed_loop.py table RESULT.json... --out docs/closed-loop.md [--strict auto|on|off]
  closed_loop.py labels RESULT.json... --out docs/alternatives.md

A lumberjack run may fly a label of the service's alternatives (issue 24) instead of the
least-fuel advisories: `--runs lumberjack@fewest-clearances:0` or `--choose LABEL`
(lumberjack_plugin.py's `choose`); `labels` writes one row per label flown, with MVP's.

`run` starts BlueSky once and flies the scenario once per run (`IC` between them), writing
DIR/SCENARIO-METHOD-lateL.json. It steps the simulation itself (`bs.sim.step()`, BlueSky's detached mode: as fast as the
machine goes, no real-time pacing) with BlueSky's defaults: OpenAP performance (its envelope
limits every commanded speed, climb and altitude), a 0.05 s time step, state-based conflict
detection with a 300 s look-ahead on a 5 NM / 1,000 ft zone (`ASAS ON`), and only one change:
`prefer_compiled = False` (see settings_file). `mvp` adds `RESO MVP`; `lumberjack` switches on
lumberjack_plugin.py (loaded with `PLUGIN LOAD LUMBERJACK`). Every step it records,
over every pair of aircraft alive: the horizontal distance (equirectangular at the pair's mean
latitude) while they are vertically closer than 1,000 ft, a loss of separation when that
distance is under 5 NM, the closest approach (the pair and moment where the larger of
distance / 5 NM and height difference / 1,000 ft is smallest, below 1 a loss), and each
aircraft's fuel (OpenAP's fuel flow every simulated second, BlueSky's every step) until it
comes within 2 NM of its exit, or passes it within 10 NM, where it is deleted.

A scenario's `# lumberjack request: {...}` comment lines hold fields every lumberjack request of
it carries: a scenario with `"vertical_orders": true` is a vertical one (issue 13), whose
lumberjack runs also count the `climb`/`descend` orders advised (in each request's last
advisory) and flown (given to BlueSky as `ALT`), and go to the table of level changes.

`table` exits 1 when a lumberjack run lost separation, received an order in the past, or
flew no level change in a vertical scenario (`--strict on`; `auto`, the default, enforces it for runs against a service that promises
orders in the future: API v2, or v1 taking reaction_s).
"""

import argparse
import json
import math
import os
import pathlib
import re
import shutil
import sys
import time

HERE = pathlib.Path(__file__).resolve().parent
SEP_NM = 5.0
VSEP_FT = 1000.0
EXIT_NM = 2.0
EXIT_ABEAM_NM = 10.0
FUEL_DT_S = 1.0
# The APIs that promise every order reaction_s after its advisory: the runs against them fail
# the table on a loss or an order in the past (v1 without the execution fields does not).
PROMISING_APIS = ("v2", "v1+execution")
LEAST_FUEL = "least-fuel"


def count_aircraft(scn):
    return len(re.findall(r">\s*CRE\s", scn.read_text()))


def request_fields(scn):
    """The fields of the scenario's `# lumberjack request: {json}` lines, merged."""
    fields = {}
    for line in scn.read_text().splitlines():
        m = re.match(r"#\s*lumberjack request:\s*(\{.*\})\s*$", line)
        if m:
            fields.update(json.loads(m[1]))
    return fields


def last_creation_s(scn):
    last = 0.0
    for line in scn.read_text().splitlines():
        m = re.match(r"(\d+):(\d+):([\d.]+)>\s*CRE\s", line)
        if m:
            last = max(last, int(m[1]) * 3600 + int(m[2]) * 60 + float(m[3]))
    return last


class Metrics:
    """Separation, losses, fuel, exits and MVP manoeuvres from BlueSky's arrays, per step."""

    def __init__(self, bs, vertical_tolerance_ft=0.5):
        self.bs = bs
        # A pair is vertically too close below 1,000 ft less this: half a foot for the
        # metre's rounding; with NOISE ON more, as its turbulence moves a level aircraft by a
        # fraction of a foot every step (monte_carlo.py).
        self.vertical_tolerance_ft = vertical_tolerance_ft
        self.min_sep_nm = math.inf
        self.min_sep_at = None
        self.closest = None  # (ratio, NM, {pair, t_s, nm, ft})
        self.in_loss = set()
        self.losses = []  # one entry per loss episode: pair, start, min distance
        self.fuel_kg = {}
        self.exited = {}
        self.deleted = set()
        self.mvp_active = {}
        self.mvp_manoeuvres = {}
        self.types = {}
        self.openap_kg = {}
        self.openap_models = {}
        self.openap_last_t = None
        self.flight_s = 0.0  # aircraft-seconds flown, to the exit

    def openap_fuel(self):
        """OpenAP's own fuel flow (openap.FuelFlow.enroute: drag polar, thrust, engine fuel
        model) at BlueSky's state (its mass, TAS, altitude, vertical rate, acceleration),
        sampled every FUEL_DT_S of simulated time."""
        import numpy as np
        from openap import FuelFlow

        bs, traf = self.bs, self.bs.traf
        now = bs.sim.simt
        if self.openap_last_t is not None and now - self.openap_last_t < FUEL_DT_S - 1e-9:
            return
        dt = 0.0 if self.openap_last_t is None else now - self.openap_last_t
        self.openap_last_t = now
        ids = list(traf.id)
        types = np.array([t.upper() for t in traf.type])
        for actype in set(types):
            if actype not in self.openap_models:
                try:
                    self.openap_models[actype] = FuelFlow(actype, use_synonym=True)
                except Exception:  # a type OpenAP lacks: flown by BlueSky as its fallback, B744
                    self.openap_models[actype] = FuelFlow("B744")
            idx = np.nonzero(types == actype)[0]
            ff = self.openap_models[actype].enroute(
                mass=traf.perf.mass[idx], tas=traf.tas[idx] / 0.514444, alt=traf.alt[idx] / 0.3048,
                vs=traf.vs[idx] / 0.00508, acc=traf.ax[idx])
            for k, i in enumerate(idx):
                if ids[i] not in self.deleted:
                    self.openap_kg[ids[i]] = self.openap_kg.get(ids[i], 0.0) + float(np.atleast_1d(ff)[k]) * dt

    def step(self):
        import numpy as np

        bs = self.bs
        traf = bs.traf
        n = traf.ntraf
        if n == 0:
            return
        dt = bs.sim.simdt
        self.openap_fuel()
        ids = list(traf.id)
        lat, lon, alt_ft = traf.lat, traf.lon, traf.alt / 0.3048
        ff = traf.perf.fuelflow
        active = getattr(traf.cr, "active", np.zeros(n, dtype=bool))
        for i, acid in enumerate(ids):
            if acid in self.deleted:
                continue
            self.types.setdefault(acid, traf.type[i])
            self.flight_s += dt
            self.fuel_kg[acid] = self.fuel_kg.get(acid, 0.0) + float(ff[i]) * dt
            was = self.mvp_active.get(acid, False)
            if active[i] and not was:
                self.mvp_manoeuvres[acid] = self.mvp_manoeuvres.get(acid, 0) + 1
            self.mvp_active[acid] = bool(active[i])
            route = traf.ap.route[i]
            if route.nwp > 0:
                dlat = (route.wplat[-1] - lat[i]) * 60.0
                dlon = (route.wplon[-1] - lon[i]) * 60.0 * math.cos(math.radians(lat[i]))
                dist = math.hypot(dlat, dlon)
                off_deg = abs((math.degrees(math.atan2(dlon, dlat)) - traf.trk[i] + 180.0) % 360.0 - 180.0)
                # At the exit, or abeam it and leaving (flown past it on a heading).
                if dist < EXIT_NM or (dist < EXIT_ABEAM_NM and off_deg > 90.0):
                    self.exited[acid] = bs.sim.simt
                    self.deleted.add(acid)
                    bs.stack.stack(f"DEL {acid}")
        if n < 2:
            return
        mlat = np.radians((lat[:, None] + lat[None, :]) / 2.0)
        dx = (lon[:, None] - lon[None, :]) * 60.0 * np.cos(mlat)
        dy = (lat[:, None] - lat[None, :]) * 60.0
        d = np.hypot(dx, dy)
        # The tolerance beyond the metre's half foot counts as height difference.
        dz = np.abs(alt_ft[:, None] - alt_ft[None, :]) + (self.vertical_tolerance_ft - 0.5)
        close_v = dz < VSEP_FT - 0.5
        iu, ju = np.triu_indices(n, 1)
        alive = np.array([a not in self.deleted for a in ids])
        pair_alive = alive[iu] & alive[ju]
        dv = d[iu, ju]
        dzv = dz[iu, ju]
        cv = close_v[iu, ju]
        if cv.any():
            k = int(np.argmin(np.where(cv, dv, np.inf)))
            if dv[k] < self.min_sep_nm:
                self.min_sep_nm = float(dv[k])
                self.min_sep_at = {"pair": [ids[iu[k]], ids[ju[k]]], "t_s": round(bs.sim.simt, 1),
                                   "ft": round(float(dzv[k]))}
        if pair_alive.any():
            # Rounded so that level-separated pairs (1,000 ft up to the metre's rounding) tie,
            # and the nearest of them horizontally is the closest.
            ratio = np.where(pair_alive, np.round(np.maximum(dv / SEP_NM, dzv / VSEP_FT), 4), np.inf)
            k = int(np.lexsort((dv, ratio))[0])
            if self.closest is None or (ratio[k], dv[k]) < self.closest[:2]:
                self.closest = (float(ratio[k]), float(dv[k]), {
                    "pair": [ids[iu[k]], ids[ju[k]]], "t_s": round(bs.sim.simt, 1),
                    "nm": round(float(dv[k]), 3), "ft": round(float(dzv[k]))})
        now_loss = set()
        for k in np.nonzero(cv & (dv < SEP_NM))[0]:
            pair = (ids[iu[k]], ids[ju[k]])
            now_loss.add(pair)
            if pair not in self.in_loss:
                self.losses.append({"pair": list(pair), "from_s": round(bs.sim.simt, 1), "min_nm": float(dv[k])})
            else:
                for loss in reversed(self.losses):
                    if tuple(loss["pair"]) == pair:
                        loss["min_nm"] = min(loss["min_nm"], float(dv[k]))
                        break
        self.in_loss = now_loss


def settings_file(workdir):
    """BlueSky's own default.cfg with `prefer_compiled = False`: the compiled geo module of
    bluesky-simulator 1.1.1 returns the same bearing from i to j as from j to i
    (`kwikqdrdist_matrix`), so the state-based detection sees a conflict from one side only
    and MVP manoeuvres one aircraft of each pair; the Python functions are right."""
    import bluesky

    text = (pathlib.Path(bluesky.__file__).parent / "resources" / "default.cfg").read_text()
    text = re.sub(r"(?m)^prefer_compiled\s*=.*$", "prefer_compiled = False", text)
    cfg = workdir / "settings.cfg"
    cfg.write_text(text)
    return cfg


def start_bluesky(workdir):
    (workdir / "plugins").mkdir(parents=True, exist_ok=True)
    for sub in ("scenario", "output", "cache"):
        (workdir / sub).mkdir(exist_ok=True)
    shutil.copy(HERE / "lumberjack_plugin.py", workdir / "plugins" / "lumberjack_plugin.py")
    import bluesky as bs

    bs.init(mode="sim", detached=True, workdir=str(workdir), configfile=str(settings_file(workdir)))
    bs.stack.stack("PLUGIN LOAD LUMBERJACK")
    bs.sim.step()
    return bs, sys.modules["bluesky.plugins.lumberjack_plugin"].client


def apply_world(bs, world):
    """The world of a Monte Carlo run (monte_carlo.py), after `IC`: the time step, the seed of
    BlueSky's own draws (turbulence, ADS-B noise), `NOISE ON`, and the actual wind, uniform
    (it replaces the scenario's)."""
    from bluesky.tools.aero import kts

    bs.stack.stack(f"DT {world['dt_s']}")
    bs.stack.stack("NOISE ON")
    bs.sim.step()
    bs.sim.setseed(world["seed"])
    wind = world["actual_wind"]
    bs.traf.wind.clear()
    if wind["speed_kt"] > 0.0:
        bs.traf.wind.addpoint(47.0, 8.0, wind["from_deg"], wind["speed_kt"] * kts)


def fly(bs, plugin, scn, method, late_s, args, world=None, choose=None):
    """One run of one scenario, in a BlueSky already started (IC resets the simulation);
    `world` (monte_carlo.py) makes it differ from the picture the requests give; `choose`,
    the label of the alternatives lumberjack's runs fly (None: the least-fuel advisories)."""
    extra = request_fields(scn)
    plugin.service = None
    bs.stack.stack(f"IC {scn}")
    bs.sim.step()
    plugin.reset_state()
    bs.stack.stack("ASAS ON")
    bs.stack.stack("RESO MVP" if method == "mvp" else "RESO OFF")
    bs.sim.step()
    if world is not None:
        apply_world(bs, world)
    api = None
    if method == "lumberjack":
        api = plugin.configure(args.url, args.api, args.deadline_s, late_s, args.verbose, args.turns, extra,
                               choose=choose)
    plugin.perturb(world)
    metrics = Metrics(bs) if world is None else Metrics(bs, world["vertical_tolerance_ft"])
    expected = count_aircraft(scn)
    t_end = last_creation_s(scn) + args.max_after_s
    wall0 = time.time()
    while bs.sim.simt < t_end:
        bs.sim.step()
        metrics.step()
        if len(metrics.exited) >= expected:
            break
    wall_s = time.time() - wall0
    orders = {}
    stats = plugin.stats
    if method == "lumberjack":
        for o in stats["orders"]:
            orders[o["acid"]] = orders.get(o["acid"], 0) + 1
    elif method == "mvp":
        orders = dict(metrics.mvp_manoeuvres)
    result = {
        "scenario": scn.stem,
        "method": method,
        "late_s": late_s if method == "lumberjack" else 0.0,
        "api": api,
        "deadline_s": args.deadline_s if method == "lumberjack" else None,
        "turns": args.turns if method == "lumberjack" else None,
        "choose": (choose or LEAST_FUEL) if method == "lumberjack" else None,
        "aircraft": expected,
        "exited": len(metrics.exited),
        "sim_s": round(bs.sim.simt, 1),
        "wall_s": round(wall_s, 1),
        "losses": metrics.losses,
        "min_separation_nm": None if math.isinf(metrics.min_sep_nm) else round(metrics.min_sep_nm, 3),
        "min_separation_at": metrics.min_sep_at,
        "closest_approach": metrics.closest[2] if metrics.closest else None,
        "request_extra": extra,
        "vertical": bool(extra.get("vertical_orders")),
        "fuel_kg": {k: round(v, 2) for k, v in sorted(metrics.openap_kg.items())},
        "fuel_bluesky_kg": {k: round(v, 2) for k, v in sorted(metrics.fuel_kg.items())},
        "not_exited": sorted(set(metrics.fuel_kg) - set(metrics.exited)),
        "exit_s": {k: round(v, 1) for k, v in sorted(metrics.exited.items())},
        "orders": orders,
        "types": metrics.types,
        "flight_h": round(metrics.flight_s / 3600.0, 4),
    }
    if method == "lumberjack":
        result["lumberjack"] = {k: stats[k] for k in ("orders_in_past", "orders_checked", "advisories",
                                                       "best_effort", "errors", "wire_errors", "requests",
                                                       "orders")}
        lead = stats["min_lead_s"]
        result["lumberjack"]["min_lead_s"] = None if math.isinf(lead) else round(lead, 3)
        result["lumberjack"]["failed_requests"] = sum(1 for q in stats["requests"] if q["status"] != 200)
        result["lumberjack"]["replans"] = stats["replans"]
        result["lumberjack"]["changed_orders"] = stats["changed_orders"]
        result["lumberjack"]["choice_flown"] = stats["choice_flown"]
        result["lumberjack"]["choice_fallbacks"] = stats["choice_fallbacks"]
        result["vertical_orders"] = {
            "advised": stats["vertical_advised"],
            "flown": sum(1 for o in stats["orders"] if o.get("kind") in ("climb", "descend"))}
    plugin.service = None
    return result


def run(args):
    scn = pathlib.Path(args.scenario).resolve()
    workdir = pathlib.Path(args.workdir).resolve()
    out_dir = pathlib.Path(args.out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    real_stdout = sys.stdout
    sys.stdout = open(os.devnull, "w")  # BlueSky prints its start-up and every echo
    try:
        bs, plugin = start_bluesky(workdir)
        for spec in args.runs.split(","):
            method, choose, late_s = parse_run(spec, args.choose)
            if args.verbose:
                sys.stdout = real_stdout
            result = fly(bs, plugin, scn, method, late_s, args, choose=choose)
            chosen = f"@{choose}" if choose and choose != LEAST_FUEL else ""
            name = f"{scn.stem}-{method}{chosen}-late{late_s:g}.json"
            (out_dir / name).write_text(json.dumps(result, indent=1))
            lj = result.get("lumberjack")
            extra = f", {lj['orders_in_past']} orders in the past, {len(lj['requests'])} requests" if lj else ""
            if lj and result["vertical"]:
                v = result["vertical_orders"]
                extra += f", {v['flown']} vertical orders flown ({v['advised']} advised)"
            ca = result["closest_approach"]
            if ca:
                extra += f", closest {ca['nm']:.2f} NM / {ca['ft']} ft ({'-'.join(ca['pair'])})"
            label = f"{method}{chosen}{' ' + format(late_s, 'g') + ' s late' if lj else ''}"
            if lj and chosen:
                extra += f", {choose} flown for {lj['choice_flown']} requests ({lj['choice_fallbacks']} fell back)"
            print(f"closed-loop: {scn.stem} {label}: {len(result['losses'])} losses, min "
                  f"{result['min_separation_nm']} NM{extra}, {result['wall_s']:.0f} s wall", file=real_stdout, flush=True)
    finally:
        sys.stdout = real_stdout


def parse_run(spec, default_choose=None):
    """(method, label, late_s) of a run spec METHOD[@LABEL][:LATE_S]: `lumberjack@fewest-clearances:10`
    flies that label's alternatives 10 s late; a lumberjack run without @LABEL flies
    `default_choose` (None: the least-fuel advisories)."""
    head, _, late = spec.partition(":")
    method, _, choose = head.partition("@")
    if method != "lumberjack":
        choose = ""
    return method, choose or (default_choose if method == "lumberjack" else None), float(late or 0.0)


def row_label(r):
    if r["method"] == "lumberjack":
        choice = r.get("choose") or LEAST_FUEL
        label = "lumberjack" if choice == LEAST_FUEL else f"lumberjack ({choice})"
        return f"{label}, on time" if r["late_s"] == 0 else f"{label}, {r['late_s']:g} s late"
    return {"mvp": "BlueSky MVP", "none": "no resolution"}[r["method"]]


def fails(r):
    """Why a lumberjack run fails the test, or None."""
    lj = r.get("lumberjack", {})
    why = [f"{n} {what}" for n, what in [
        (len(r["losses"]), "losses of separation"), (lj.get("orders_in_past", 0), "orders in the past"),
        (lj.get("failed_requests", 0), "failed requests"), (lj.get("wire_errors", 0), "wire errors"),
        (len(r["not_exited"]), "aircraft short of their exit")] if n]
    if r.get("vertical") and r.get("vertical_orders", {}).get("flown", 0) == 0:
        why.append(f"no level change flown in a vertical scenario ({r['vertical_orders']['advised']} advised)")
    return ", ".join(why) or None


SCENARIOS = ["crossing", "head-on", "four-way", "roundabout-8", "climb-crossing", "sector-hour",
             "vertical-head-on", "vertical-crossing", "vertical-crossing-pair"]
MAIN_COLUMNS = ["scenario (aircraft)", "method", "losses of separation", "min separation (NM)",
                "extra fuel, OpenAP (kg)", "extra fuel, BlueSky's model (kg)", "orders per aircraft (mean / max)",
                "orders in the past", "requests / advisories"]
# The level changes' table: the separation as the smallest distance within 1,000 ft (and the
# height difference then) and as the closest approach, and the level orders.
VERTICAL_COLUMNS = MAIN_COLUMNS[:3] + [
    "min separation within 1,000 ft (NM, at ft)", "closest approach (NM / ft, pair)",
    "level orders flown (advised)"] + MAIN_COLUMNS[4:]


def row(r, base, vertical):
    def extra(key):
        if r["scenario"] not in base or key not in r:
            return "n/a"
        return f"{sum(r[key].values()) - sum(base[r['scenario']][key].values()):+.1f}"

    per = [r["orders"].get(a, 0) for a in r["fuel_kg"]]
    mean = sum(per) / max(len(per), 1)
    lj = r.get("lumberjack")
    past = "-"
    reqs = "-"
    if lj:
        past = f"{lj['orders_in_past']} of {lj['orders_checked']}"
        if lj.get("min_lead_s") is not None:
            past += f" (earliest {lj['min_lead_s']:+.1f} s)"
        failed = lj.get("failed_requests", 0)
        reqs = f"{len(lj['requests'])}{f' ({failed} failed)' if failed else ''} / {lj['advisories']}"
    mins = "-" if r["min_separation_nm"] is None else f"{r['min_separation_nm']:.2f}"
    losses = len(r["losses"])
    loss_txt = str(losses) if not losses else f"**{losses}** (min {min(x['min_nm'] for x in r['losses']):.2f} NM)"
    if r["not_exited"]:
        loss_txt += f", {len(r['not_exited'])} never reached the exit"
    unit = " manoeuvres" if r["method"] == "mvp" else ""
    cells = [f"{r['scenario']} ({r['aircraft']})", row_label(r), loss_txt, mins]
    if vertical:
        at = r.get("min_separation_at") or {}
        if r["min_separation_nm"] is not None and "ft" in at:
            cells[-1] += f" at {at['ft']} ft"
        ca = r.get("closest_approach")
        cells.append(f"{ca['nm']:.2f} / {ca['ft']} ({'-'.join(ca['pair'])})" if ca else "-")
        v = r.get("vertical_orders")
        cells.append(f"{v['flown']} ({v['advised']})" if v else "-")
    cells += [extra("fuel_kg"), extra("fuel_bluesky_kg"), f"{mean:.1f} / {max(per, default=0)}{unit}", past, reqs]
    return "| " + " | ".join(cells) + " |"


def markdown(results, base, vertical):
    columns = VERTICAL_COLUMNS if vertical else MAIN_COLUMNS
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += [row(r, base, vertical) for r in results]
    return "\n".join(lines) + "\n"


def replace_between(text, marker, block):
    """`text` with what lies between `<!-- marker -->` and `<!-- /marker -->` replaced by
    `block` (the pair appended at the end if absent)."""
    open_, close = f"<!-- {marker} -->", f"<!-- /{marker} -->"
    if open_ not in text or close not in text:
        return text.rstrip("\n") + f"\n\n{open_}\n{block}{close}\n"
    head, rest = text.split(open_, 1)
    return head + open_ + "\n" + block + close + rest.split(close, 1)[1]


def table(args):
    results = [json.loads(pathlib.Path(p).read_text()) for p in args.results]
    order = {"lumberjack": 0, "mvp": 1, "none": 2}
    rank = {name: k for k, name in enumerate(SCENARIOS)}
    results.sort(key=lambda r: (rank.get(r["scenario"], len(rank)), r["scenario"], order[r["method"]], r["late_s"],
                                r.get("choose") or ""))
    base = {r["scenario"]: r for r in results if r["method"] == "none"}
    strict_failures, report_failures = [], []
    for r in results:
        why = fails(r) if r["method"] == "lumberjack" else None
        if why:
            strict = args.strict == "on" or (args.strict == "auto" and r["api"] in PROMISING_APIS)
            (strict_failures if strict else report_failures).append(f"{r['scenario']} {row_label(r)}: {why}")
    sections = [("table", [r for r in results if not r.get("vertical")], False),
                ("vertical-table", [r for r in results if r.get("vertical")], True)]
    text = "".join(markdown(rs, base, vertical) + "\n" for _, rs, vertical in sections if rs)
    if args.out:
        doc = pathlib.Path(args.out)
        content = doc.read_text() if doc.exists() else "# Closed loop\n"
        for marker, rs, vertical in sections:
            if not rs:  # a run of other scenarios leaves this table as it is
                continue
            apis = sorted({r["api"] for r in rs if r["api"]})
            turns = sorted({r.get("turns") or "absolute" for r in rs if r["method"] == "lumberjack"})
            stamp = (f"API {', '.join(apis)}; deadline_s {', '.join(sorted({str(r['deadline_s']) for r in rs if r['deadline_s']}))}; "
                     f"turns {', '.join(turns)}; "
                     f"written {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} by `scripts/closed-loop.sh{args.command_suffix}`.")
            content = replace_between(content, marker, stamp + "\n\n" + markdown(rs, base, vertical))
        doc.write_text(content)
    print(text)
    for name in report_failures:
        print(f"closed-loop: {name} (API v1: reported, not enforced)")
    for name in strict_failures:
        print(f"closed-loop: FAIL {name}")
    return 1 if strict_failures else 0


def fuel_kg(r):
    return sum(r["fuel_kg"].values())


def label_rows(results):
    """Per flown label (and MVP): over every scenario it flew, the losses, the orders per
    aircraft, the fuel (OpenAP) against MVP, the least-fuel runs and no resolution of the
    same scenarios, and the requests that flew the label or fell back to the least fuel."""
    by = {}
    for r in results:
        key = f"{r.get('choose') or LEAST_FUEL}" if r["method"] == "lumberjack" else r["method"]
        if r["method"] == "lumberjack" and r["late_s"]:
            key += f", {r['late_s']:g} s late"
        by.setdefault(key, {})[r["scenario"]] = r
    least, mvp, none = by.get(LEAST_FUEL, {}), by.get("mvp", {}), by.get("none", {})

    def against(runs, base):
        both = [s for s in runs if s in base]
        if not both:
            return "n/a"
        return f"{sum(fuel_kg(runs[s]) - fuel_kg(base[s]) for s in both):+.1f} ({len(both)})"

    rows = []
    for key, runs in by.items():
        if key == "none":
            continue
        losses = sum(len(r["losses"]) for r in runs.values())
        lossy = sorted(s for s, r in runs.items() if r["losses"])
        per = [r["orders"].get(a, 0) for r in runs.values() for a in r["fuel_kg"]]
        moved = [n for n in per if n]
        flown = sum(r.get("lumberjack", {}).get("choice_flown", 0) for r in runs.values())
        fell = sum(r.get("lumberjack", {}).get("choice_fallbacks", 0) for r in runs.values())
        requests = sum(len(r.get("lumberjack", {}).get("requests", [])) for r in runs.values())
        same = sum(1 for r in runs.values() for q in r.get("lumberjack", {}).get("requests", [])
                   if q.get("same_as_least_fuel"))
        rows.append({
            "label": "BlueSky MVP (manoeuvres)" if key == "mvp" else key,
            "scenarios": len(runs),
            "losses": f"{losses}" + (f" ({', '.join(lossy)})" if lossy else ""),
            "orders": f"{sum(per) / max(len(per), 1):.2f} / {sum(moved) / max(len(moved), 1):.2f} / {max(per, default=0)}",
            "vs_none": against(runs, none),
            "vs_mvp": "-" if key == "mvp" else against(runs, mvp),
            "vs_least": "-" if key == LEAST_FUEL else against(runs, least),
            "flown": "-" if key in (LEAST_FUEL, "mvp") else f"{flown} / {fell} of {requests}",
            "same": "-" if key in (LEAST_FUEL, "mvp") else f"{same} of {flown}",
        })
    order = {LEAST_FUEL: 0, "BlueSky MVP (manoeuvres)": 99}
    rows.sort(key=lambda x: (order.get(x["label"], 1), x["label"]))
    return rows


LABEL_COLUMNS = [("label flown", "label"), ("scenarios", "scenarios"), ("losses of separation", "losses"),
                 ("orders per aircraft (all / moved / max)", "orders"),
                 ("fuel vs no resolution, kg (scenarios)", "vs_none"), ("fuel vs MVP, kg (scenarios)", "vs_mvp"),
                 ("fuel vs least fuel, kg (scenarios)", "vs_least"),
                 ("requests flying the label / fallen back, of requests", "flown"),
                 ("label's plan = the least-fuel plan, of the requests flying it", "same")]


def scenario_lines(results, scenarios):
    """Per scenario, per label flown: losses, orders per aircraft, fuel against the least-fuel
    run (OpenAP, kg), and `(fallback)` when no request of it flew the label."""
    runs = {}
    for r in results:
        if r["method"] == "lumberjack" and not r["late_s"]:
            runs.setdefault(r["scenario"], {})[r.get("choose") or LEAST_FUEL] = r
    labels_flown = sorted({k for v in runs.values() for k in v}, key=lambda k: (k != LEAST_FUEL, k))
    lines = ["| scenario (aircraft) | " + " | ".join(labels_flown) + " |", "|" + "---|" * (len(labels_flown) + 1)]
    for scenario in scenarios:
        mine = runs.get(scenario, {})
        least = mine.get(LEAST_FUEL)
        cells = []
        for label in labels_flown:
            r = mine.get(label)
            if r is None:
                cells.append("-")
                continue
            per = [r["orders"].get(a, 0) for a in r["fuel_kg"]]
            cell = f"{len(r['losses'])} · {sum(per) / max(len(per), 1):.2f}"
            if least is not None and label != LEAST_FUEL:
                cell += f" · {fuel_kg(r) - fuel_kg(least):+.1f} kg"
            lj = r.get("lumberjack", {})
            if label != LEAST_FUEL and not lj.get("choice_flown") and lj.get("choice_fallbacks"):
                cell += " (fallback)"
            cells.append(cell)
        aircraft = next(iter(mine.values()))["aircraft"] if mine else "?"
        lines.append(f"| {scenario} ({aircraft}) | " + " | ".join(cells) + " |")
    return lines


def labels(args):
    """The closed loop per label: one row per label flown (closed-loop.sh --labels), then
    one row per scenario."""
    results = [json.loads(pathlib.Path(p).read_text()) for p in args.results]
    rows = label_rows(results)
    lines = ["| " + " | ".join(c for c, _ in LABEL_COLUMNS) + " |", "|" + "---|" * len(LABEL_COLUMNS)]
    lines += ["| " + " | ".join(str(x[k]) for _, k in LABEL_COLUMNS) + " |" for x in rows]
    scenarios = sorted({r["scenario"] for r in results}, key=lambda s: (SCENARIOS.index(s) if s in SCENARIOS else 99, s))
    lines += ["", "Per scenario, each label on time: losses · orders per aircraft · fuel against the least-fuel run "
              "(OpenAP); `(fallback)`: no request of the run received that label, so it flew the least-fuel plan.", ""]
    lines += scenario_lines(results, scenarios)
    text = "\n".join(lines) + "\n"
    if args.out:
        doc = pathlib.Path(args.out)
        stamp = (f"Scenarios: {', '.join(scenarios)}; deadline_s "
                 f"{', '.join(sorted({str(r['deadline_s']) for r in results if r['deadline_s']}))}; written "
                 f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} by `scripts/closed-loop.sh{args.command_suffix}`.")
        doc.write_text(replace_between(doc.read_text(), "closed-loop-labels", stamp + "\n\n" + text))
    print(text)
    for r in results:
        why = fails(r) if r["method"] == "lumberjack" else None
        if why:
            print(f"closed-loop: {r['scenario']} {row_label(r)}: {why}")
    return 0


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("scenario")
    r.add_argument("--runs", default="lumberjack:0,lumberjack:10,mvp,none",
                   help="comma-separated METHOD[@LABEL][:LATE_S], METHOD one of lumberjack, mvp, none; "
                        "lumberjack@LABEL flies that label's alternatives")
    r.add_argument("--choose", default=None,
                   help="the label of the alternatives every lumberjack run without @LABEL flies "
                        "(fewest-clearances, horizontal-only, vertical-only, speed-only, preferred-movers; "
                        "default least-fuel: the advisories)")
    r.add_argument("--url", default="http://127.0.0.1:8080")
    r.add_argument("--api", choices=["auto", "v1", "v1+execution", "v2"], default="auto",
                   help="auto: detected; v1+execution: v1 that takes reaction_s, execution_delay_s, bank_deg")
    r.add_argument("--deadline-s", type=float, default=2.0)
    r.add_argument("--turns", choices=["true", "absolute"], default="true",
                   help="a turn's heading_deg converted to true with the plan's breakpoints, or as it is")
    r.add_argument("--max-after-s", type=float, default=1800.0, help="simulated time after the last creation")
    r.add_argument("--workdir", default=str(HERE.parent.parent / "target" / "closed-loop" / "work"))
    r.add_argument("--out-dir", required=True)
    r.add_argument("--verbose", action="store_true")
    t = sub.add_parser("table")
    t.add_argument("results", nargs="+")
    t.add_argument("--out")
    t.add_argument("--strict", choices=["auto", "on", "off"], default="auto")
    t.add_argument("--command-suffix", default="")
    lb = sub.add_parser("labels", help="the per-label table of runs flying alternatives (closed-loop.sh --labels)")
    lb.add_argument("results", nargs="+")
    lb.add_argument("--out")
    lb.add_argument("--command-suffix", default="")
    args = p.parse_args()
    if args.cmd == "run":
        run(args)
        return 0
    return table(args) if args.cmd == "table" else labels(args)


if __name__ == "__main__":
    sys.exit(main())
