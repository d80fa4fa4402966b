//! The paper's experiments: `table1` (trajectory counts of Table 1's rows on a 3-aircraft
//! Roundabout, beside the paper's), `table2` (Crossing Flows with 2/4/6/8 aircraft on Table 2's
//! four (p;m;n) rows), `graph1` (the 3-aircraft Roundabout over Table 1's rows) and `graph2`
//! (the Roundabout with 2 to 10 aircraft at about 850 trajectories each).

use super::compare::{footer, header, row, table_head};
use super::{conflict, BenchArgs};

use lumberjack_core::scenario::{self, Noise};
use lumberjack_core::search::Solver;
use lumberjack_core::trajectory::{generate, Discretisation};

/// Table 1 of the paper: (segments, orders, granularity, manoeuvres, mean legal trajectories).
const TABLE1: [(u8, u8, u8, usize, f64); 9] = [
    (4, 2, 2, 17, 785.47),
    (5, 2, 2, 17, 1761.61),
    (4, 3, 2, 17, 2836.8),
    (6, 2, 2, 17, 3478.37),
    (7, 2, 2, 17, 5930.66),
    (8, 2, 2, 17, 9409.97),
    (6, 2, 3, 33, 13989.03),
    (4, 3, 3, 33, 20982.39),
    (7, 2, 3, 33, 24225.66),
];

pub(super) fn table1(args: &BenchArgs, _: &[Solver]) -> anyhow::Result<()> {
    println!(
        "## Table 1: trajectories per aircraft, 3-aircraft Roundabout (profile {})\n",
        args.profile.name()
    );
    table_head(&[
        "p",
        "m",
        "g",
        "n (paper)",
        "n (ours)",
        "legal trajectories (paper)",
        "legal (ours, mean)",
        "ours / paper",
        "enumerated (ours, mean)",
    ]);
    let runs = args.runs.min(20);
    for (p, m, g, n_paper, t_paper) in TABLE1 {
        let d = Discretisation::new(p, m, g);
        let (mut legal, mut enumerated, mut count) = (0usize, 0usize, 0usize);
        for k in 0..runs {
            let c = conflict(
                &scenario::roundabout_in(args.profile, 3, args.seed + k as u64, Noise::PAPER),
                args,
            )?;
            for a in &c.aircraft {
                let s = generate(a, &c.zones, &c.wind, &c.execution, &d, &|| false).set;
                legal += s.len();
                enumerated += s.enumerated;
                count += 1;
            }
        }
        let mean = legal as f64 / count as f64;
        println!(
            "| {p} | {m} | {g} | {n_paper} | {} | {t_paper:.0} | {mean:.0} | {:+.1} % | {:.0} |",
            d.choices_per_segment(),
            100.0 * (mean / t_paper - 1.0),
            enumerated as f64 / count as f64
        );
    }
    println!("\n(mean over {runs} noisy instances x 3 aircraft)\n");
    Ok(())
}

/// One discretisation of Table 2, with the paper's figures.
struct Table2Row {
    disc: (u8, u8, u8),
    /// Legal trajectories per aircraft.
    trajectories: f64,
    /// The optimum's fuel (kg) for 2, 4, 6 and 8 aircraft; `None`: no method finished.
    optimum_kg: [Option<f64>; 4],
}

const TABLE2: [Table2Row; 4] = [
    Table2Row {
        disc: (2, 2, 3),
        trajectories: 929.0,
        optimum_kg: [Some(19.68), Some(42.15), Some(67.57), Some(93.22)],
    },
    Table2Row {
        disc: (4, 2, 2),
        trajectories: 1924.0,
        optimum_kg: [Some(17.46), Some(36.85), Some(62.30), Some(87.69)],
    },
    Table2Row {
        disc: (5, 2, 2),
        trajectories: 3694.0,
        optimum_kg: [Some(18.32), Some(39.75), None, None],
    },
    Table2Row {
        disc: (7, 2, 2),
        trajectories: 9809.0,
        optimum_kg: [Some(17.28), None, None, None],
    },
];

/// Table 2's aircraft counts.
const TABLE2_AIRCRAFT: [usize; 4] = [2, 4, 6, 8];

/// Table 2's trajectory counts beside the paper's (generation only, so every row).
fn table2_counts(args: &BenchArgs) -> anyhow::Result<()> {
    table_head(&[
        "aircraft",
        "p",
        "m",
        "g",
        "legal trajectories (paper)",
        "legal (ours, mean)",
        "ours / paper",
        "optimum, paper (kg)",
    ]);
    let runs = args.runs.min(20);
    for (k, n) in TABLE2_AIRCRAFT.into_iter().enumerate() {
        if n > args.max_aircraft {
            continue;
        }
        for row in &TABLE2 {
            let (p, m, g) = row.disc;
            let (t_paper, optima) = (row.trajectories, row.optimum_kg);
            let d = Discretisation::new(p, m, g);
            let (mut legal, mut count) = (0usize, 0usize);
            for run in 0..runs {
                let seed = args.seed + run as u64;
                let c = conflict(
                    &scenario::crossing_flows_in(args.profile, n, seed, Noise::PAPER),
                    args,
                )?;
                for a in &c.aircraft {
                    legal += generate(a, &c.zones, &c.wind, &c.execution, &d, &|| false)
                        .set
                        .len();
                    count += 1;
                }
            }
            let mean = legal as f64 / count as f64;
            println!(
                "| {n} | {p} | {m} | {g} | {t_paper:.0} | {mean:.0} | {:+.1} % | {} |",
                100.0 * (mean / t_paper - 1.0),
                optima[k].map_or("-".into(), |o| format!("{o:.2}"))
            );
        }
    }
    println!("\n(mean over {runs} noisy instances)\n");
    Ok(())
}

pub(super) fn table2(args: &BenchArgs, methods: &[Solver]) -> anyhow::Result<()> {
    println!(
        "## Table 2: Crossing Flows (profile {})\n",
        args.profile.name()
    );
    table2_counts(args)?;
    header("aircraft", methods, args);
    for n in TABLE2_AIRCRAFT {
        if n > args.max_aircraft {
            continue;
        }
        for &Table2Row {
            disc: (p, m, g), ..
        } in &TABLE2
        {
            row(
                &n.to_string(),
                args,
                methods,
                Discretisation::new(p, m, g),
                &|seed| scenario::crossing_flows_in(args.profile, n, seed, Noise::PAPER),
            )?;
        }
    }
    footer(args);
    Ok(())
}

pub(super) fn graph1(args: &BenchArgs, methods: &[Solver]) -> anyhow::Result<()> {
    println!("## Fig. graph1: 3-aircraft Roundabout against trajectories per aircraft\n");
    header("aircraft", methods, args);
    for (p, m, g, _, _) in TABLE1 {
        row("3", args, methods, Discretisation::new(p, m, g), &|seed| {
            scenario::roundabout_in(args.profile, 3, seed, Noise::PAPER)
        })?;
    }
    footer(args);
    Ok(())
}

pub(super) fn graph2(args: &BenchArgs, methods: &[Solver]) -> anyhow::Result<()> {
    println!(
        "## Fig. graph2: Roundabout against aircraft count, about 850 trajectories per aircraft\n"
    );
    header("aircraft", methods, args);
    for n in 2..=10usize {
        if n > args.max_aircraft {
            continue;
        }
        row(
            &n.to_string(),
            args,
            methods,
            Discretisation::new(4, 2, 2),
            &|seed| scenario::roundabout_in(args.profile, n, seed, Noise::PAPER),
        )?;
    }
    footer(args);
    Ok(())
}
