//! ToulBar2 interop (paper, Section 3.2): the instance as a `.wcsp` text, and the parsing of
//! ToulBar2's answers. Variables are the aircraft, values their trajectories in cost order
//! (value `k` of variable `i` is trajectory `k` of aircraft `i`'s sorted set: that is the map
//! back), unary costs fuel in grams, binary hard constraints the incompatible pairs at the top
//! cost. Unlike the lazy searches, this enumerates every pair: that is the format's nature,
//! and the cost the paper measures as "generation".
//!
//! Text in, text out: running the binary is the shell's business.

use std::fmt::Write as _;

use super::{Meter, StopReason};
use crate::separation::Separation;

/// Statistics of an export.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ExportStats {
    pub compat_checks: u64,
    pub binary_constraints: usize,
    pub tuples: u64,
}

/// The `.wcsp` text, with `top` the cost that stands for "forbidden": `ub` when given (the
/// paper gives the greedy cost + 1), otherwise the sum of every aircraft's dearest trajectory
/// plus one.
pub fn export(
    name: &str,
    sep: &Separation<'_>,
    ub: Option<i64>,
    meter: &mut Meter<'_>,
) -> Result<(String, i64, ExportStats), StopReason> {
    let n = sep.aircraft();
    let top = ub.unwrap_or_else(|| {
        (0..n)
            .map(|i| sep.set(i).cost_g.last().copied().unwrap_or(0))
            .sum::<i64>()
            + 1
    });
    let mut stats = ExportStats::default();
    let mut binaries = String::new();
    for i in 0..n {
        for j in (i + 1)..n {
            if !sep.interacts(i, j) {
                continue;
            }
            let (li, lj) = (sep.set(i).len(), sep.set(j).len());
            let mut bad: Vec<(u32, u32)> = Vec::new();
            let mut good: Vec<(u32, u32)> = Vec::new();
            for a in 0..li {
                for b in 0..lj {
                    meter.step()?;
                    stats.compat_checks += 1;
                    if sep.compatible(i, a, j, b) {
                        good.push((a as u32, b as u32));
                    } else {
                        bad.push((a as u32, b as u32));
                    }
                }
                meter.memory((bad.len() + good.len()) * 8 + binaries.len())?;
            }
            if bad.is_empty() {
                continue;
            }
            stats.binary_constraints += 1;
            // List whichever of the two is shorter.
            let (default, listed, cost) = if bad.len() <= good.len() {
                (0, &bad, top)
            } else {
                (top, &good, 0)
            };
            stats.tuples += listed.len() as u64;
            let _ = writeln!(binaries, "2 {i} {j} {default} {}", listed.len());
            for (a, b) in listed {
                let _ = writeln!(binaries, "{a} {b} {cost}");
            }
        }
    }
    let max_dom = (0..n).map(|i| sep.set(i).len()).max().unwrap_or(0);
    let mut out = String::with_capacity(binaries.len() + 64 * n);
    let _ = writeln!(
        out,
        "{name} {n} {max_dom} {} {top}",
        n + stats.binary_constraints
    );
    let doms: Vec<String> = (0..n).map(|i| sep.set(i).len().to_string()).collect();
    let _ = writeln!(out, "{}", doms.join(" "));
    for i in 0..n {
        let set = sep.set(i);
        let _ = writeln!(out, "1 {i} {top} {}", set.len());
        for (k, c) in set.cost_g.iter().enumerate() {
            let _ = writeln!(out, "{k} {}", c.min(&top));
        }
    }
    out.push_str(&binaries);
    Ok((out, top, stats))
}

/// What ToulBar2 said.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Toulbar2Answer {
    /// `Optimum: C`, with the values of the last solution printed.
    Optimum {
        cost: i64,
        values: Option<Vec<usize>>,
    },
    /// A solution without proof (time limit after a `New solution`).
    Feasible {
        cost: i64,
        values: Option<Vec<usize>>,
    },
    NoSolution,
    TimeLimit,
    /// Output we do not understand, kept for the error message.
    Unknown(String),
}

/// Parses ToulBar2 1.x's standard output (run with `-s` so that solutions are printed).
pub fn parse_toulbar2_output(out: &str) -> Toulbar2Answer {
    let mut last_cost: Option<i64> = None;
    let mut values: Option<Vec<usize>> = None;
    let mut optimum: Option<i64> = None;
    let mut no_solution = false;
    let mut time_limit = false;
    let mut lines = out.lines().peekable();
    while let Some(line) = lines.next() {
        let l = line.trim();
        if let Some(rest) = l.strip_prefix("New solution:") {
            last_cost = first_int(rest);
            // With -s the values follow on the next line.
            if let Some(next) = lines.peek() {
                let parsed: Option<Vec<usize>> = next
                    .split_whitespace()
                    .map(|t| t.parse::<usize>().ok())
                    .collect();
                if let Some(v) = parsed.filter(|v| !v.is_empty()) {
                    values = Some(v);
                    lines.next();
                }
            }
        } else if let Some(rest) = l.strip_prefix("Optimum:") {
            optimum = first_int(rest);
        } else if l.starts_with("No solution") {
            no_solution = true;
        } else if l.contains("Time limit expired") {
            time_limit = true;
        }
    }
    match (optimum, last_cost) {
        (Some(cost), _) => Toulbar2Answer::Optimum { cost, values },
        (None, Some(cost)) => Toulbar2Answer::Feasible { cost, values },
        (None, None) if no_solution => Toulbar2Answer::NoSolution,
        (None, None) if time_limit => Toulbar2Answer::TimeLimit,
        _ => Toulbar2Answer::Unknown(out.chars().take(2000).collect()),
    }
}

fn first_int(s: &str) -> Option<i64> {
    s.split_whitespace()
        .next()
        .and_then(|t| t.parse::<i64>().ok())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Conflict, Limits};
    use crate::scenario::{self, Noise};
    use crate::search::{tests::sets_for, Budget};
    use crate::trajectory::Discretisation;

    #[test]
    fn export_is_well_formed() {
        let c = Conflict::new(
            &scenario::roundabout(3, 1, Noise::PAPER),
            &Limits::default(),
        )
        .expect("valid");
        let sets = sets_for(&c, Discretisation::new(2, 1, 1));
        let sep = Separation::new(&c, sets.iter().collect(), 5.0);
        let b = Budget::unlimited();
        let (text, top, stats) = export("t", &sep, None, &mut b.meter()).expect("export");
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().expect("header").split(' ').collect();
        assert_eq!(header[1], "3");
        assert_eq!(header[4].parse::<i64>().expect("top"), top);
        assert_eq!(
            header[3].parse::<usize>().expect("count"),
            3 + stats.binary_constraints
        );
        assert!(stats.binary_constraints > 0);
    }

    #[test]
    fn parses_answers() {
        let out = "Read 3 variables\nNew solution: 1520 (0 backtracks, 3 nodes, depth 4)\n 0 2 1\nOptimum: 1520 in 0 backtracks and 3 nodes\n";
        assert_eq!(
            parse_toulbar2_output(out),
            Toulbar2Answer::Optimum {
                cost: 1520,
                values: Some(vec![0, 2, 1])
            }
        );
        assert_eq!(
            parse_toulbar2_output("No solution found by DFBB"),
            Toulbar2Answer::NoSolution
        );
        assert_eq!(
            parse_toulbar2_output(
                "New solution: 9 (1 backtracks)\n 1 1\n\nTime limit expired... Aborting..."
            ),
            Toulbar2Answer::Feasible {
                cost: 9,
                values: Some(vec![1, 1])
            }
        );
        assert!(matches!(
            parse_toulbar2_output("garbage"),
            Toulbar2Answer::Unknown(_)
        ));
    }
}
