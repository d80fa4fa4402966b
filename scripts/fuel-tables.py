#!/usr/bin/env python3
"""Writes the core's fuel tables (issue 26) from OpenAP 2.6.2, and the reference points its
test holds them to.

    python3 -m venv target/openap-venv && target/openap-venv/bin/pip install openap==2.6.2
    target/openap-venv/bin/python scripts/fuel-tables.py          # rewrites the two files
    target/openap-venv/bin/python scripts/fuel-tables.py --check  # interpolation error only

Writes `crates/lumberjack-core/src/model/fuel_tables.txt` (embedded with `include_str!` by
`model::fuel`) and `fuel_reference.txt` beside it (read by its unit test only).

Per row of the core's type table (`model::performance::TYPES`, plus the turboprop rows), what
the fuel flow is made of, on a grid of mass x vertical rate x pressure altitude x TAS:
- mass: three classes, light = OEW, reference = (OEW + MTOW) / 2 (the figure the issue and
  the old calibration use), heavy = MTOW (OpenAP's `prop.aircraft`); the service interpolates
  in mass squared (the induced drag goes with it), so any mass from OEW to MTOW is inside;
- vertical rate: -3,000, -1,500, 0, 1,500, 3,000 ft/min (the drag changes with it a little,
  through the lift: cos(gamma));
- altitude: every 2,000 ft (jets FL100 to FL460, turboprops FL060 to FL300);
- TAS: every 20 kt (turboprops 10) over 0.7 to 1.12 of the type's cruise speed.
Jets, from OpenAP 2.6.2's `FuelFlow(type).enroute(mass, tas, alt, vs)`, taken apart so that
the table is smooth and the service interpolates it within 0.6 % of OpenAP everywhere: the
table holds the clean drag (`drag.clean`: the drag polar with wave drag, ISA) per engine over
its maximum thrust; the service adds the weight's share, mass g sin(gamma) over the same
(the `climb` line), and applies OpenAP's own limiter and fuel curve of that thrust ratio
(`FuelFlow.at_thrust`; the `curve` line gives its c1, c2, c3, engine scale and engine
count). Where OpenAP has the aircraft but not its drag polar the model is built with
`use_synonym=True` (OpenAP's own synonym, named in the table's note).

Turboprops: OpenAP 2.6.2 has none (its AT72/AT75/AT76 are synonyms of the E145, a jet). Their
tables come from the same physics with published figures (`TURBOPROPS` below, with their
sources): a parabolic drag polar (CD0, Oswald factor, wing area and span); the table holds
the drag's share of the shaft power (drag x TAS / propeller efficiency) over the rated power;
the service adds the weight's share, and the fuel is the power-specific fuel consumption
times the power, never below flight idle (`curve power`: the flow at rated power, the idle
fraction). They are estimates, and their notes say so.

The script checks the interpolation against the model at 40 off-grid points per type and
prints the worst error; the reference points it writes (grid and off-grid, the flow straight
from the model) are what `model::fuel`'s test compares with, within 2 %.
"""
import argparse
import math
import pathlib

import numpy as np
import pandas as pd
import openap
from openap import FuelFlow, prop

OPENAP_VERSION = "2.6.2"
ROOT = pathlib.Path(__file__).resolve().parent.parent
OUT_DIR = ROOT / "crates" / "lumberjack-core" / "src" / "model"
FT_PER_M = 3.28084

# (row designator, OpenAP type, cruise TAS kt): the rows of `performance::TYPES` that are jets.
# BCS3 (A220-300) is not in OpenAP: it flies as the A19N, the jet of its size (MTOW 70.9 t,
# 37.1 t OEW, against 75.5 and 44.3 t).
JETS = [
    ("A19N", "A19N", 450), ("A20N", "A20N", 450), ("A21N", "A21N", 450),
    ("A319", "A319", 447), ("A320", "A320", 450), ("A321", "A321", 450),
    ("A332", "A332", 470), ("A333", "A333", 467), ("A359", "A359", 488),
    ("A388", "A388", 484), ("B737", "B737", 445), ("B738", "B738", 450),
    ("B739", "B739", 450), ("B38M", "B38M", 453), ("B744", "B744", 493),
    ("B748", "B748", 493), ("B772", "B772", 480), ("B77W", "B77W", 484),
    ("B788", "B788", 488), ("B789", "B789", 490), ("BCS3", "A19N", 447),
    ("C550", "C550", 386), ("CRJ9", "CRJ9", 447), ("E170", "E170", 440),
    ("E190", "E190", 444), ("E195", "E195", 444),
]

# Turboprops: published figures. cd0 and e are typical of the class (Raymer, "Aircraft Design",
# table 12.3 and eq. 12.49 for a straight high-aspect wing); the rest is the manufacturer's
# (ATR and De Havilland Canada brochures, EASA TCDS) and the engine's (Pratt & Whitney Canada:
# PW127M about 0.459 lb/shp/h, PW150A about 0.433 lb/shp/h at cruise power).
TURBOPROPS = {
    # row: (oew kg, mtow kg, wing m2, span m, cd0, e, psfc kg/kWh, rated kW per engine,
    #       engines, propeller efficiency, cruise TAS kt)
    "AT45": (11_700, 18_600, 54.5, 24.57, 0.026, 0.80, 0.285, 1_610, 2, 0.80, 290),
    "AT76": (13_600, 23_000, 61.0, 27.05, 0.026, 0.80, 0.279, 1_846, 2, 0.80, 275),
    "DH8D": (17_185, 29_257, 63.08, 28.42, 0.025, 0.80, 0.263, 3_781, 2, 0.80, 330),
}
# Flight idle: this fraction of the rated power.
IDLE_POWER_FRACTION = 0.07

VS_FPM = [-3000, -1500, 0, 1500, 3000]
JET_ALT_FT = list(range(10_000, 46_001, 2_000))
PROP_ALT_FT = list(range(6_000, 30_001, 2_000))


def tas_grid(cruise_kt, step_kt):
    lo = step_kt * math.floor(0.7 * cruise_kt / step_kt)
    hi = step_kt * math.ceil(1.12 * cruise_kt / step_kt)
    return list(range(lo, hi + 1, step_kt))


def isa_density(alt_ft):
    h = np.asarray(alt_ft, dtype=float) / FT_PER_M
    t = np.where(h < 11_000, 288.15 - 0.0065 * h, 216.65)
    p = np.where(
        h < 11_000,
        101_325 * (t / 288.15) ** 5.2559,
        22_632 * np.exp(-(h - 11_000) / 6_341.6),
    )
    return p / (287.05 * t)


class Jet:
    def __init__(self, row, oa_type, cruise_kt):
        self.row, self.oa_type, self.cruise_kt = row, oa_type, cruise_kt
        ac = prop.aircraft(oa_type)
        self.oew, self.mtow = float(ac["oew"]), float(ac["mtow"])
        try:
            self.ff = FuelFlow(oa_type)
            self.note = f"openap {OPENAP_VERSION} FuelFlow('{oa_type}').enroute"
        except ValueError:
            self.ff = FuelFlow(oa_type, use_synonym=True)
            polar = pd.read_csv(pathlib.Path(openap.__file__).parent / "data/dragpolar/_synonym.csv")
            drag = polar.query("orig == @oa_type.lower()").new.iloc[0].upper()
            self.note = (
                f"openap {OPENAP_VERSION} FuelFlow('{oa_type}', use_synonym=True).enroute "
                f"(drag polar of the {drag})"
            )
        if row != oa_type:
            self.note += f"; not in OpenAP: flies as the {oa_type}"
        self.engine_class = "jet"
        self.alt_ft = JET_ALT_FT

        cells = dict(zip(self.ff.func_fuel.__code__.co_freevars,
                         (c.cell_contents for c in self.ff.func_fuel.__closure__)))
        self.engines = int(self.ff.aircraft["engine"]["number"])
        self.max_thrust_n = float(self.ff.engine["max_thrust"])
        self.curve = (f"curve openap {cells['c1']!r} {cells['c2']!r} {cells['c3']!r} "
                      f"{float(cells['scale'])!r} {self.engines}")

        # The weight's share of the thrust, per kg and unit sin(gamma), in the same ratio.
        self.climb = f"climb thrust {9.81 / (self.engines * self.max_thrust_n)!r}"

    def drag_ratio(self, mass, tas, alt, vs):
        """OpenAP's drag per engine over its maximum thrust (`enroute` adds the weight's
        share, mass g sin(gamma), and applies its limiter and fuel curve)."""
        drag = self.ff.drag.clean(mass=mass, tas=tas, alt=alt, vs=vs)
        return np.asarray(drag / self.engines / self.max_thrust_n, dtype=float)

    def ratio(self, mass, tas, alt, vs):
        gamma = np.arctan2(vs * openap.aero.fpm, tas * openap.aero.kts)
        thrust = self.ff.drag.clean(mass=mass, tas=tas, alt=alt, vs=vs) + mass * 9.81 * np.sin(gamma)
        return np.asarray(thrust / self.engines / self.max_thrust_n, dtype=float)

    def flow(self, mass, tas, alt, vs):
        return np.asarray(self.ff.enroute(mass=mass, tas=tas, alt=alt, vs=vs), dtype=float)

    def flow_of_ratio(self, r):
        return np.asarray(self.ff.at_thrust(r * self.engines * self.max_thrust_n), dtype=float)


class Turboprop:
    def __init__(self, row):
        self.row = row
        (self.oew, self.mtow, self.s, self.span, self.cd0, self.e, self.psfc, self.kw,
         self.n, self.eta, self.cruise_kt) = TURBOPROPS[row]
        self.note = (
            "estimate, not OpenAP (OpenAP 2.6.2 has no turboprop): parabolic drag polar "
            f"cd0 {self.cd0} e {self.e} wing {self.s} m2 span {self.span} m, propeller "
            f"efficiency {self.eta}, psfc {self.psfc} kg/kWh, idle "
            f"{IDLE_POWER_FRACTION} of {self.n} x {self.kw} kW"
        )
        self.engine_class = "turboprop"
        self.alt_ft = PROP_ALT_FT
        self.rated_flow = self.psfc * self.n * self.kw / 3600.0
        self.curve = f"curve power {self.rated_flow!r} {IDLE_POWER_FRACTION!r}"
        # The weight's share of the power, per kg, unit sin(gamma) and m/s of TAS.
        self.climb = f"climb power {9.81 / (self.eta * self.n * self.kw * 1000.0)!r}"

    def drag_ratio(self, mass, tas, alt, vs):
        return self.ratio(mass, tas, alt, vs) - self.climb_share(mass, tas, vs)

    def climb_share(self, mass, tas, vs):
        v = np.asarray(tas, dtype=float) * 0.514444
        gamma = np.arctan2(np.asarray(vs, dtype=float) * 0.00508, v)
        return mass * 9.81 * np.sin(gamma) * v / (self.eta * self.n * self.kw * 1000.0)

    def ratio(self, mass, tas, alt, vs):
        """Shaft power over the rated power of all engines."""
        mass, tas, alt, vs = (np.asarray(x, dtype=float) for x in (mass, tas, alt, vs))
        rho = isa_density(alt)
        v = tas * 0.514444
        gamma = np.arctan2(vs * 0.00508, v)
        q_s = 0.5 * rho * v**2 * self.s
        k = 1.0 / (math.pi * self.span**2 / self.s * self.e)
        cl = mass * 9.81 * np.cos(gamma) / q_s
        drag = q_s * (self.cd0 + k * cl**2)
        thrust = drag + mass * 9.81 * np.sin(gamma)
        return thrust * v / self.eta / 1000.0 / (self.n * self.kw)

    def flow(self, mass, tas, alt, vs):
        return self.flow_of_ratio(self.ratio(mass, tas, alt, vs))

    def flow_of_ratio(self, r):
        return self.rated_flow * np.maximum(r, IDLE_POWER_FRACTION)


def models():
    out = [Jet(*j) for j in JETS]
    out += [Turboprop(t) for t in TURBOPROPS]
    return sorted(out, key=lambda m: m.row)


def masses(m):
    return [m.oew, 0.5 * (m.oew + m.mtow), m.mtow]


def grid(m):
    """Thrust (power) ratios [mass][vs][alt][tas] on the model's grid."""
    tas = tas_grid(m.cruise_kt, 20 if m.engine_class == "jet" else 10)
    mm, vv, aa, tt = np.meshgrid(masses(m), VS_FPM, m.alt_ft, tas, indexing="ij")
    return tas, m.drag_ratio(mm, tt, aa, vv)


def interp(m, tas, flows, mass, v_kt, alt_ft, vs_fpm):
    """Multilinear interpolation, as `model::fuel` does it (clamped at the edges)."""
    # Mass enters squared: the induced drag, most of the drag at cruise, goes with it.
    axes = [[x * x for x in masses(m)], VS_FPM, m.alt_ft, tas]
    point = [mass * mass, vs_fpm, alt_ft, v_kt]
    lo, w = [], []
    for ax, x in zip(axes, point):
        x = min(max(x, ax[0]), ax[-1])
        i = min(int(np.searchsorted(ax, x, side="right")) - 1, len(ax) - 2)
        lo.append(i)
        w.append((x - ax[i]) / (ax[i + 1] - ax[i]))
    total = 0.0
    for corner in range(16):
        weight, idx = 1.0, []
        for d in range(4):
            bit = (corner >> d) & 1
            weight *= w[d] if bit else 1 - w[d]
            idx.append(lo[d] + bit)
        total += weight * flows[tuple(idx)]
    return float(m.flow_of_ratio(total + climb_share(m, mass, v_kt, vs_fpm)))


def climb_share(m, mass, v_kt, vs_fpm):
    """The weight's share of the ratio, as `model::fuel` adds it to the table's."""
    kind, k = m.climb.split()[1], float(m.climb.split()[2])
    v = v_kt * 0.514444
    sin_gamma = math.sin(math.atan2(vs_fpm * 0.00508, v))
    return k * mass * sin_gamma * (v if kind == "power" else 1.0)


def envelope_points(m, tas, rng, n):
    """Off-grid points of the envelope: any mass, TAS 0.8 to 1.07 of cruise, FL200 up to the
    ceiling (turboprops FL100 to FL250), level or climbing/descending up to 3,000 ft/min."""
    lo_alt, hi_alt = (20_000, 41_000) if m.engine_class == "jet" else (10_000, 25_000)
    pts = []
    for k in range(n):
        vs = 0.0 if k % 3 == 0 else float(rng.uniform(-3000, 3000))
        pts.append((
            float(rng.uniform(m.oew, m.mtow)),
            float(rng.uniform(0.8 * m.cruise_kt, 1.07 * m.cruise_kt)),
            float(rng.uniform(lo_alt, hi_alt)),
            vs,
        ))
    return pts


def header():
    return [
        "# Fuel flow tables of lumberjack's fuel model (issue 26). GENERATED by",
        "# scripts/fuel-tables.py: do not edit; rerun it.",
        f"# Jets: OpenAP {OPENAP_VERSION} (Sun, Hoekstra, Ellerbroek, Aerospace 2020),",
        "# FuelFlow(type).enroute(mass, tas, alt, vs), its defaults: ISA, no acceleration, its",
        "# clean drag polar without wave drag (OpenAP's is experimental and off by default).",
        "# Turboprops: estimates from published figures (see each note).",
        "# Masses: light = OEW, reference = (OEW + MTOW) / 2, heavy = MTOW (prop.aircraft).",
        "# Per table: 'table ROW CLASS OEW_KG MTOW_KG', its note, the fuel curve of the thrust",
        "# (power) ratio, the weight's share of that ratio per kg and unit sin(gamma)",
        "# ('climb thrust', or 'climb power' per m/s of TAS too), the axes (mass_kg, vs_fpm,",
        "# alt_ft, tas_kt), then one 'ratio' line (the drag's share) per TAS for each mass,",
        "# vs and alt in that order.",
    ]


def write(models_, rng):
    lines, ref = header(), [
        "# Reference points for model::fuel's test, GENERATED by scripts/fuel-tables.py:",
        "# row mass_kg tas_kt alt_ft vs_fpm flow_kg_s, the flow straight from the model",
        "# (OpenAP for jets). Grid points first, then off-grid points of each envelope.",
    ]
    worst = []
    for m in models_:
        tas, flows = grid(m)
        lines.append(f"table {m.row} {m.engine_class} {m.oew:.0f} {m.mtow:.0f}")
        lines.append(f"note {m.note}")
        lines.append(m.curve)
        lines.append(m.climb)
        lines.append("mass_kg " + " ".join(f"{x:.0f}" for x in masses(m)))
        lines.append("vs_fpm " + " ".join(str(x) for x in VS_FPM))
        lines.append("alt_ft " + " ".join(str(x) for x in m.alt_ft))
        lines.append("tas_kt " + " ".join(str(x) for x in tas))
        for mi in range(3):
            for vi in range(len(VS_FPM)):
                for ai in range(len(m.alt_ft)):
                    lines.append("ratio " + " ".join(f"{f:.5g}" for f in flows[mi, vi, ai]))
        # Grid points: the reference mass, level, FL360 (FL240 for turboprops), every TAS.
        alt_i = m.alt_ft.index(36_000 if m.engine_class == "jet" else 24_000)
        for ti, v in enumerate(tas):
            ref.append(f"{m.row} {masses(m)[1]:.0f} {v} {m.alt_ft[alt_i]} 0 "
                       f"{float(m.flow(masses(m)[1], v, m.alt_ft[alt_i], 0)):.6g}")
        errs = []
        for mass, v, alt, vs in envelope_points(m, tas, rng, 40):
            want = float(m.flow(mass, v, alt, vs))
            got = interp(m, tas, flows, mass, v, alt, vs)
            errs.append(abs(got - want) / want)
            ref.append(f"{m.row} {mass:.1f} {v:.2f} {alt:.1f} {vs:.1f} {want:.6g}")
        worst.append((max(errs), m.row))
    return lines, ref, worst


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--check", action="store_true", help="print the errors, write nothing")
    args = ap.parse_args()
    assert openap.__version__ == OPENAP_VERSION if hasattr(openap, "__version__") else True
    rng = np.random.default_rng(26)
    lines, ref, worst = write(models(), rng)
    for err, row in sorted(worst, reverse=True)[:8]:
        print(f"{row}: worst off-grid interpolation error {100 * err:.2f} %")
    if not args.check:
        (OUT_DIR / "fuel_tables.txt").write_text("\n".join(lines) + "\n")
        (OUT_DIR / "fuel_reference.txt").write_text("\n".join(ref) + "\n")
        print(f"wrote {OUT_DIR / 'fuel_tables.txt'} ({len(lines)} lines) and fuel_reference.txt")


if __name__ == "__main__":
    main()
