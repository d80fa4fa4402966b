#!/usr/bin/env python3
"""Prints the OpenAP 2.6.2 figures behind `model::performance::VERTICAL_TYPES` (issue 13).

    python3 -m venv /tmp/oap && /tmp/oap/bin/pip install openap==2.6.2
    /tmp/oap/bin/python scripts/openap_vertical.py

Per type, at mid mass (OEW + (MTOW - OEW) / 2) and its cruise TAS (450 kt, the C550 386):
the ceiling (ft), the level fuel flow's fit g(h) = 1 + a x + b x^2 (x in 1,000 ft from
FL350, through FL310, FL350, FL390), the climb's extra flow per 1,000 ft/min (at 1,500),
the idle descent's ratio (at 2,000 ft/min), WRAP's constant-Mach climb and descent rates
(ft/min), and the raw flows the core's test compares with.
"""
from openap import FuelFlow, WRAP, prop

FT_PER_M = 3.28084
FPM_PER_MPS = 196.85

for t in ["A320", "B738", "E190", "A333", "B789", "B77W", "A388", "C550"]:
    ac = prop.aircraft(t)
    mass = ac["oew"] + 0.5 * (ac["mtow"] - ac["oew"])
    ff = FuelFlow(t)
    tas = 386 if t == "C550" else 450

    def flow(alt, vs=0):
        return float(ff.enroute(mass=mass, tas=tas, alt=alt, vs=vs))

    f350 = flow(35000)
    g = {x: flow(35000 + 1000 * x) / f350 for x in (-4, 4)}
    a = (g[4] - g[-4]) / 8
    b = (g[4] + g[-4] - 2) / 32
    climb = (flow(35000, 1500) / f350 - 1) / 1.5
    idle = flow(35000, -2000) / f350
    # OpenAP has no WRAP kinematics for the C550; it stands in with the E190's.
    w = WRAP("E190" if t == "C550" else t)
    climb_fpm = w.climb_vs_conmach()["default"] * FPM_PER_MPS
    descent_fpm = -w.descent_vs_conmach()["default"] * FPM_PER_MPS
    print(
        f"{t}: ceiling {ac['ceiling'] * FT_PER_M:.0f} ft, a {a:.5f}, b {b:.5f}, "
        f"climb {climb:.4f}, idle {idle:.4f}, rates {climb_fpm:.0f}/{descent_fpm:.0f} ft/min; "
        f"flows FL310 {flow(31000):.3f}, FL390 {flow(39000):.3f}, "
        f"climb {flow(35000, 1500):.3f}, descent {flow(35000, -2000):.3f} kg/s"
    )
