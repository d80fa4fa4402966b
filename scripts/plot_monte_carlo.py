#!/usr/bin/env python3
"""Plots the closed loop's Monte Carlo (issue 23, scripts/monte-carlo.sh): the distributions
behind the table in docs/closed-loop.md.

Left: each run's smallest separation while within 1,000 ft (NM), per method, inside and
outside the assumptions (a dot a run, the 5 NM minimum drawn, runs above TOP_NM drawn at it;
a run with no pair ever within 1,000 ft has no dot). Right: losses of separation per flight hour, per method, inside,
outside and over all runs.

    target/plot-venv/bin/python scripts/plot_monte_carlo.py target/monte-carlo/results docs/monte-carlo.svg
"""

import pathlib
import random
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent / "clients" / "bluesky"))
import monte_carlo  # noqa: E402

LABEL = {"lumberjack": "lumberjack", "mvp": "BlueSky MVP", "none": "no resolution"}
COLOUR = {"inside": "tab:blue", "outside": "tab:orange"}
TOP_NM = 12.0  # the region of interest: losses and near misses, not pairs far apart


def main(src, dst):
    runs = monte_carlo.load(src)
    rows = monte_carlo.summary(runs)
    methods = [m for m in monte_carlo.METHODS if any(m in r for r in runs.values())]
    fig, (left, right) = plt.subplots(1, 2, figsize=(12, 4.8))
    jitter = random.Random(0)  # the dots' horizontal spread only
    for k, method in enumerate(methods):
        for group, offset in (("inside", -0.18), ("outside", 0.18)):
            ys = [m[method]["min_separation_nm"] for m in runs.values()
                  if method in m and m[method]["min_separation_nm"] is not None
                  and (group == "inside") == monte_carlo.inside(m["lumberjack"])]
            ys = [min(y, TOP_NM) for y in ys]
            xs = [k + offset + jitter.uniform(-0.08, 0.08) for _ in ys]
            left.scatter(xs, ys, s=10, alpha=0.6, color=COLOUR[group],
                         label=f"{group} the assumptions" if k == 0 else None)
    left.axhline(5.0, color="black", linewidth=0.8, linestyle="--")
    left.set_ylim(0.0, TOP_NM + 0.5)
    left.set_xticks(range(len(methods)), [LABEL[m] for m in methods])
    left.set_ylabel("smallest separation within 1,000 ft (NM)")
    left.set_title("each run's closest pair")
    left.legend(loc="upper right", fontsize=8)
    width = 0.27
    for j, group in enumerate(("inside", "outside", "all")):
        vals = [rows[(m, group)]["per_h"] if (m, group) in rows else 0.0 for m in methods]
        bars = right.bar([k + (j - 1) * width for k in range(len(methods))], vals, width,
                         label={"inside": "inside the assumptions", "outside": "outside", "all": "all runs"}[group],
                         color={"inside": "tab:blue", "outside": "tab:orange", "all": "tab:grey"}[group])
        right.bar_label(bars, fmt="%.2f", fontsize=7)
    right.set_xticks(range(len(methods)), [LABEL[m] for m in methods])
    right.set_ylabel("losses of separation per flight hour")
    right.set_yscale("symlog", linthresh=0.1)
    right.set_title("losses per flight hour")
    right.legend(fontsize=8)
    n_in = sum(1 for m in runs.values() if monte_carlo.inside(m["lumberjack"]))
    fig.suptitle(f"Closed-loop Monte Carlo, {len(runs)} seeds ({n_in} inside the assumptions)")
    fig.tight_layout()
    fig.savefig(dst)


if __name__ == "__main__":
    main(*sys.argv[1:3])
