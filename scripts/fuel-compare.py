#!/usr/bin/env python3
"""Flies lumberjack's advisories through OpenAP 2.6.2 and compares their extra fuel (issue 26).

    target/openap-venv/bin/python scripts/fuel-compare.py [--bin target/test-release/lumberjack]

Both sums run over the same aircraft (see below). For every conflict (the `examples/*.json` files and a few `lumberjack scenario` instances, the
benchmarks' generators), solves it offline twice on one fixed discretisation (exact search,
`--segments 4 --max-orders 2 --granularity 2`, deterministic): with the fuel tables (the
default, `--profile realistic`) and with the paper's model (`--profile paper`). For each plan
it prints the orders by kind and the extra fuel two ways:
- the service's `extra_fuel_kg`;
- OpenAP's: every aircraft's trajectory (its breakpoints: TAS linear between them, altitude
  at the vertical rate) flown at 1 s steps through `FuelFlow(type).enroute(mass, tas, alt,
  vs)` at the mass the advisory reports (else (OEW + MTOW) / 2), less the same for its
  nominal trajectory (the aircraft solved alone and locked); plus, for an aircraft that
  leaves below its own level, OpenAP's price of the climb back to it (at WRAP's
  constant-Mach climb rate, 1,000 ft/min without one), as the service charges it.
Aircraft OpenAP has no model of (turboprops), and aircraft whose nominal trajectory alone is not
the service's reference of extra fuel (one on a heading: alone it holds the heading, the
service's reference flies direct), are left out of both sums, and counted.

Exits 1 when `--check` is given and a tables plan's extra fuel differs from OpenAP's by more
than max(1 kg, 5 %).
"""
import argparse
import glob
import json
import pathlib
import subprocess
import sys
import tempfile
import warnings

import numpy as np
from openap import WRAP, FuelFlow, prop

warnings.filterwarnings("ignore")
ROOT = pathlib.Path(__file__).resolve().parent.parent
DISC = ["--segments", "4", "--max-orders", "2", "--granularity", "2"]
SCENARIOS = [
    ("roundabout", 4, 1), ("roundabout", 4, 2), ("roundabout", 6, 3),
    ("crossing", 4, 1), ("crossing", 6, 2), ("crossing", 6, 3), ("overtake", 2, 1),
]
FLOWS = {}


def fuel_flow(model):
    if model not in FLOWS:
        try:
            FLOWS[model] = FuelFlow(model)
        except ValueError:
            try:
                FLOWS[model] = FuelFlow(model, use_synonym=True)
            except Exception:  # noqa: BLE001 - OpenAP raises several kinds
                FLOWS[model] = None
        except Exception:  # noqa: BLE001
            FLOWS[model] = None
    return FLOWS[model]


def openap_type(model):
    return "A19N" if model == "BCS3" else model


def mass_of(ac):
    m = ac["performance_model"].get("mass_kg")
    if m is not None:
        return m
    p = prop.aircraft(openap_type(ac["performance_model"]["model"]), use_synonym=True)
    return 0.5 * (p["oew"] + p["mtow"])


def profile(traj, t_end):
    """TAS, altitude and vertical rate at the middle of every second to `t_end`."""
    t = np.arange(0.5, t_end, 1.0)
    ts = np.array([p["t_s"] for p in traj])
    tas = np.interp(t, ts, [p["speed_kt"] for p in traj])
    k = np.clip(np.searchsorted(ts, t, side="right") - 1, 0, len(traj) - 1)
    vs = np.array([traj[i]["vertical_rate_fpm"] for i in k])
    alt = np.array([traj[i]["alt_ft"] for i in k]) + vs * (t - ts[k]) / 60.0
    return t, tas, alt, vs


def openap_kg(ff, mass, traj, t_end):
    if t_end <= 0.5:
        return 0.0
    _, tas, alt, vs = profile(traj, t_end)
    return float(np.sum(ff.enroute(mass=mass, tas=tas, alt=alt, vs=vs)))


def climb_back_kg(ff, model, mass, speed_kt, from_ft, to_ft):
    if to_ft - from_ft <= 1e-6:
        return 0.0
    try:
        rate = WRAP(model).climb_vs_conmach()["default"] * 196.85
    except Exception:  # noqa: BLE001
        rate = 1000.0
    n = max(1, int(round(60.0 * (to_ft - from_ft) / rate)))
    alt = from_ft + (to_ft - from_ft) * (np.arange(n) + 0.5) / n
    climb = ff.enroute(mass=mass, tas=speed_kt, alt=alt, vs=rate)
    level = ff.enroute(mass=mass, tas=speed_kt, alt=alt, vs=0)
    return float(np.sum(climb - level))


def solve(binary, doc, profile_name):
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
        json.dump(doc, f)
    out = subprocess.run(
        [binary, "solve", f.name, "--profile", profile_name, "--timeout-s", "20", *DISC],
        capture_output=True, text=True, check=False,
    )
    try:
        return json.loads(out.stdout)
    except json.JSONDecodeError:
        return None


def advisory_of(result):
    if not result:
        return None
    return result.get("advisory") or result.get("best") or (result if "aircraft" in result else None)


def nominal(binary, doc, i, profile_name):
    alone = dict(doc)
    ac = dict(doc["aircraft"][i])
    ac["manoeuvrable"] = False
    alone["aircraft"] = [ac]
    alone.pop("forbidden_zones", None)
    return advisory_of(solve(binary, alone, profile_name))


def compare(binary, name, doc, profile_name):
    adv = advisory_of(solve(binary, doc, profile_name))
    if adv is None:
        return None
    kinds = {}
    total_oa, total_service, skipped = 0.0, 0.0, 0
    for i, ac in enumerate(adv["aircraft"]):
        for o in ac["orders"]:
            kinds[o["kind"]] = kinds.get(o["kind"], 0) + 1
        model = openap_type(ac["performance_model"]["model"])
        ff = fuel_flow(model)
        nom = nominal(binary, doc, i, profile_name)
        # The reference of `extra_fuel_kg` is the service's direct flight; alone and locked,
        # an aircraft on a heading flies that heading instead: such an aircraft is left out.
        reference_kg = ac["fuel_kg"] - ac["extra_fuel_kg"]
        if ff is None or nom is None or abs(nom["aircraft"][0]["fuel_kg"] - reference_kg) > 0.5:
            skipped += 1
            continue
        mass = mass_of(ac)
        plan = openap_kg(ff, mass, ac["trajectory"], ac["exit_t_s"])
        own = nom["aircraft"][0]
        base = openap_kg(ff, mass, own["trajectory"], own["exit_t_s"])
        last, own_last = ac["trajectory"][-1], own["trajectory"][-1]
        back = climb_back_kg(ff, model, mass, last["speed_kt"], last["alt_ft"], own_last["alt_ft"])
        total_oa += plan + back - base
        total_service += ac["extra_fuel_kg"]
    return {
        "name": name, "profile": profile_name, "service_kg": total_service,
        "openap_kg": total_oa, "orders": kinds, "skipped": skipped,
    }


def conflicts(binary):
    for path in sorted(glob.glob(str(ROOT / "examples" / "*.json"))):
        yield pathlib.Path(path).stem, json.loads(pathlib.Path(path).read_text())
    for kind, n, seed in SCENARIOS:
        out = subprocess.run(
            [binary, "scenario", kind, "--aircraft", str(n), "--seed", str(seed)],
            capture_output=True, text=True, check=True,
        )
        yield f"{kind}-{n}-s{seed}", json.loads(out.stdout)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default=str(ROOT / "target" / "test-release" / "lumberjack"))
    ap.add_argument("--check", action="store_true")
    args = ap.parse_args()
    rows, bad = [], []
    print("| conflict | model | orders | extra fuel, service (kg) | extra fuel, OpenAP (kg) |")
    print("|---|---|---|---:|---:|")
    for name, doc in conflicts(args.bin):
        for profile_name in ("realistic", "paper"):
            r = compare(args.bin, name, doc, profile_name)
            if r is None:
                print(f"| {name} | {profile_name} | no advisory | | |")
                continue
            rows.append(r)
            orders = ", ".join(f"{k} {v}" for k, v in sorted(r["orders"].items())) or "none"
            skip = f" ({r['skipped']} aircraft left out)" if r["skipped"] else ""
            model = "tables" if profile_name == "realistic" else "paper"
            print(f"| {name} | {model} | {orders} | {r['service_kg']:.1f} | "
                  f"{r['openap_kg']:.1f}{skip} |")
            if profile_name == "realistic":
                if abs(r["service_kg"] - r["openap_kg"]) > max(1.0, 0.05 * abs(r["openap_kg"])):
                    bad.append(r["name"])
    for model in ("realistic", "paper"):
        tally = {}
        for r in rows:
            if r["profile"] == model:
                for k, v in r["orders"].items():
                    tally[k] = tally.get(k, 0) + v
        label = "tables" if model == "realistic" else "paper"
        print(f"\n{label}: orders by kind over all plans: {dict(sorted(tally.items()))}")
    agree = sum(1 for r in rows if r["profile"] == "realistic") - len(bad)
    print(f"\ntables plans within max(1 kg, 5 %) of OpenAP: {agree}; not: {bad}")
    if args.check and bad:
        sys.exit(1)


if __name__ == "__main__":
    main()
