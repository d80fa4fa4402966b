#!/usr/bin/env python3
"""Plots `lumberjack bench density` (issue 20): time and cost against the size of the work.

Reads the CSV the benchmark writes (`--density-csv`) and writes an SVG with two panels, both
against the work (conflicting pairs for the airway grids, aircraft for the circles, which are
one conflict each): on the left the time to the first separated advisory, to every cluster of
at most 8 aircraft resolved and to every cluster resolved (log scale, the 1 s budget drawn);
on the right the extra fuel at the deadline.

    python3 -m venv target/plot-venv && target/plot-venv/bin/pip install matplotlib
    target/plot-venv/bin/python scripts/plot_density.py docs/density.csv docs/density.svg
"""

import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def number(row, key):
    value = row.get(key, "")
    return float(value) if value else None


def main(src, dst):
    with open(src, newline="") as f:
        rows = list(csv.DictReader(f))
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.2))
    for kind, marker in (("grid", "s"), ("circle", "o")):
        picked = [r for r in rows if r["kind"] == kind]
        # The work: conflicting pairs for the sectors, aircraft for the circles (all in one
        # conflict), so that both read as "how much there is to resolve".
        size = [
            float(r["conflicts"]) if kind == "grid" else float(r["aircraft"]) for r in picked
        ]
        for key, style, label in (
            ("first_s", "-", "first separated"),
            ("small_s", "--", "clusters <= 8 resolved"),
            ("all_s", ":", "all resolved"),
        ):
            pts = [(x, number(r, key)) for x, r in zip(size, picked) if number(r, key) is not None]
            if pts:
                left.plot(
                    [p[0] for p in pts],
                    [p[1] for p in pts],
                    linestyle=style,
                    marker=marker,
                    label=f"{kind}: {label}",
                )
        pts = [(x, number(r, "extra_kg")) for x, r in zip(size, picked) if number(r, "extra_kg") is not None]
        if pts:
            right.plot([p[0] for p in pts], [p[1] for p in pts], marker=marker, label=kind)
    left.set_xlabel("work: conflicting pairs (grids) / aircraft (circles)")
    left.set_ylabel("seconds (log)")
    left.set_yscale("log")
    left.axhline(1.0, color="grey", linewidth=0.5)
    left.set_title("time to advice")
    left.legend(fontsize=7)
    right.set_xlabel("work: conflicting pairs (grids) / aircraft (circles)")
    right.set_ylabel("extra fuel at the deadline (kg)")
    right.set_title("cost of the resolution")
    right.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(dst)


if __name__ == "__main__":
    main(
        sys.argv[1] if len(sys.argv) > 1 else "target/density.csv",
        sys.argv[2] if len(sys.argv) > 2 else "docs/density.svg",
    )
