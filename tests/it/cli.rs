//! The command line's documented exit codes (`src/cli.rs`, README): 0 solved, 2 invalid input
//! or flags, 3 no solution within the search space, 4 the time limit before any solution, 1
//! anything else. Each runs the real release binary on a file or on standard input and checks
//! the code and what the binary says (the JSON report on stdout, the message on stderr).
//!
//! `bench vertical` is run once on a tiny instance, for the shape of its tables.
//!
//! The report's `status` strings are being retyped; these tests check that a `status` field
//! and `cost_g` are there, and the value of `status` only where the outcome fixes it.

use std::io::Write;
use std::path::PathBuf;
use std::process::{Command, Output, Stdio};

use crate::common::toulbar2_installed;
use serde_json::Value;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Runs `lumberjack` with `args`, feeding `stdin` when given, with `env` added.
fn lumberjack(args: &[&str], stdin: Option<&[u8]>, env: &[(&str, &str)]) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_lumberjack"));
    cmd.args(args)
        .current_dir(root())
        .stdin(if stdin.is_some() {
            Stdio::piped()
        } else {
            Stdio::null()
        })
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    for (k, v) in env {
        cmd.env(k, v);
    }
    let mut child = cmd.spawn().expect("the lumberjack binary runs");
    if let Some(bytes) = stdin {
        // Written whole, then closed: `solve -` reads to the end.
        child
            .stdin
            .take()
            .expect("piped stdin")
            .write_all(bytes)
            .expect("write stdin");
    }
    child.wait_with_output().expect("lumberjack exits")
}

fn code(out: &Output) -> i32 {
    out.status
        .code()
        .unwrap_or_else(|| panic!("killed by a signal: {out:?}"))
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The JSON report `solve` prints, with its `status` (a string) and `cost_g` (number or null).
fn report(out: &Output) -> Value {
    let v: Value = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "stdout is not JSON ({e}): {}\nstderr: {}",
            String::from_utf8_lossy(&out.stdout),
            stderr(out)
        )
    });
    assert!(v["status"].is_string(), "no status: {v}");
    assert!(v.get("cost_g").is_some(), "no cost_g: {v}");
    v
}

/// A head-on pair in a corridor 5 NM wide between two forbidden zones, longer than both
/// flights' room to turn: no trajectory keeps them 5 NM apart, whatever the discretisation.
const CORRIDOR: &str = r#"{
  "aircraft": [
    { "callsign": "DLH4AB", "type": "A321",
      "position": {"x_nm": -50.0, "y_nm": 0.0}, "altitude_ft": 37000, "speed_kt": 450,
      "exit": {"x_nm": 50.0, "y_nm": 0.0} },
    { "callsign": "EZY12K", "type": "A20N",
      "position": {"x_nm": 50.0, "y_nm": 1.0}, "altitude_ft": 37000, "speed_kt": 445,
      "exit": {"x_nm": -50.0, "y_nm": 1.0} }
  ],
  "forbidden_zones": [
    { "name": "NORTH", "polygon": [{"x_nm": -45, "y_nm": 3}, {"x_nm": 45, "y_nm": 3},
                                   {"x_nm": 45, "y_nm": 60}, {"x_nm": -45, "y_nm": 60}] },
    { "name": "SOUTH", "polygon": [{"x_nm": -45, "y_nm": -2}, {"x_nm": 45, "y_nm": -2},
                                   {"x_nm": 45, "y_nm": -60}, {"x_nm": -45, "y_nm": -60}] }
  ],
  "vertical_orders": false
}"#;

const SMALL: [&str; 6] = ["--segments", "2", "--max-orders", "1", "--granularity", "1"];

#[test]
fn exit_0_when_solved_from_a_file() {
    let mut args = vec!["solve", "examples/crossing.json"];
    args.extend(SMALL);
    let out = lumberjack(&args, None, &[]);
    assert_eq!(code(&out), 0, "stderr: {}", stderr(&out));
    let v = report(&out);
    assert!(v["cost_g"].as_i64().is_some_and(|c| c > 0), "{v}");
    assert!(v["advisory"].is_object(), "{v}");
}

#[test]
fn exit_0_when_solved_from_stdin() {
    let body = std::fs::read(root().join("examples/crossing.json")).expect("example");
    let mut args = vec!["solve", "-"];
    args.extend(SMALL);
    let out = lumberjack(&args, Some(&body), &[]);
    assert_eq!(code(&out), 0, "stderr: {}", stderr(&out));
    assert!(report(&out)["cost_g"].as_i64().is_some(), "{:?}", out);
}

#[test]
fn exit_2_for_input_that_is_not_a_conflict() {
    let mut args = vec!["solve", "-"];
    args.extend(SMALL);
    for body in [
        &b"{ not json"[..],
        br#"{"aircraft": []}"#,
        // A deadline for the exit earlier than the direct flight could make.
        br#"{"aircraft": [{"callsign": "A1", "type": "A320",
              "position": {"x_nm": 0, "y_nm": 0}, "altitude_ft": 35000, "speed_kt": 450,
              "exit": {"x_nm": 80, "y_nm": 0}, "exit_by_s": 10}]}"#,
    ] {
        let out = lumberjack(&args, Some(body), &[]);
        assert_eq!(
            code(&out),
            2,
            "{}: stderr {}",
            String::from_utf8_lossy(body),
            stderr(&out)
        );
        assert!(out.stdout.is_empty(), "no report for bad input: {out:?}");
        assert!(stderr(&out).starts_with("lumberjack"), "{}", stderr(&out));
    }
    let out = lumberjack(&["solve", "examples/no-such-file.json"], None, &[]);
    assert_eq!(code(&out), 2, "{}", stderr(&out));
    assert!(
        stderr(&out).contains("no-such-file.json"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn exit_2_for_bad_flags() {
    for (args, says) in [
        // Refused by clap.
        (
            &["solve", "examples/crossing.json", "--no-such-flag"][..],
            "--no-such-flag",
        ),
        (
            &["solve", "examples/crossing.json", "--solver", "magic"],
            "magic",
        ),
        // Refused by `solve` itself.
        (
            &["solve", "examples/crossing.json", "--timeout-s", "0"],
            "--timeout-s",
        ),
        (
            &["solve", "examples/crossing.json", "--segments", "2"],
            "--segments",
        ),
    ] {
        let out = lumberjack(args, None, &[]);
        assert_eq!(code(&out), 2, "{args:?}: {}", stderr(&out));
        assert!(stderr(&out).contains(says), "{args:?}: {}", stderr(&out));
    }
}

#[test]
fn exit_3_when_the_search_space_has_no_solution() {
    for disc in [["2", "1", "1"], ["3", "2", "2"]] {
        let args = [
            "solve",
            "-",
            "--segments",
            disc[0],
            "--max-orders",
            disc[1],
            "--granularity",
            disc[2],
        ];
        let out = lumberjack(&args, Some(CORRIDOR.as_bytes()), &[]);
        assert_eq!(code(&out), 3, "{disc:?}: stderr {}", stderr(&out));
        let v = report(&out);
        assert!(v["cost_g"].is_null(), "{v}");
        assert!(v["advisory"].is_null(), "{v}");
        // The search did run: both aircraft had legal trajectories.
        let counts = v["trajectories"].as_array().expect("trajectories");
        assert!(
            counts.len() == 2 && counts.iter().all(|c| c.as_u64() > Some(0)),
            "{v}"
        );
        assert!(stderr(&out).contains("no solution"), "{}", stderr(&out));
    }
}

/// Without a fixed discretisation the anytime ladder runs, and maps its end to the same codes.
#[test]
fn the_anytime_ladder_exits_0_when_solved_and_3_when_nothing_is() {
    let out = lumberjack(
        &["solve", "examples/crossing.json", "--workers", "1"],
        None,
        &[],
    );
    assert_eq!(code(&out), 0, "stderr: {}", stderr(&out));
    let v = report(&out);
    assert_eq!(v["mode"], "anytime", "{v}");
    assert!(v["cost_g"].as_i64().is_some(), "{v}");

    // A deadline far beyond the ladder's few seconds, so that only "no solution" can end it;
    // orders from T+0 (the freeze horizon counts the deadline: 611 s would leave the ladder
    // nothing to try, and it would wait for the deadline).
    let mut corridor: Value = serde_json::from_str(CORRIDOR).expect("corridor");
    corridor["deadline_s"] = 600.into();
    corridor["reaction_s"] = Value::Null;
    let body = serde_json::to_vec(&corridor).expect("json");
    let out = lumberjack(&["solve", "-", "--workers", "1"], Some(&body), &[]);
    assert_eq!(code(&out), 3, "stderr: {}", stderr(&out));
    let v = report(&out);
    assert_eq!(v["mode"], "anytime", "{v}");
    // No separated set: the least bad one is printed, flagged, and the exit code says so.
    assert_eq!(v["advisory"]["separated"], false, "{v}");
    assert_eq!(v["solver"], "best_effort", "{v}");
    assert!(stderr(&out).contains("no solution"), "{}", stderr(&out));
}

/// The corridor has no horizontal way out, but a level change is one: with vertical orders
/// (the default) it is solved, by a climb or a descent.
#[test]
fn the_corridor_is_solved_by_a_level_change() {
    let mut corridor: Value = serde_json::from_str(CORRIDOR).expect("corridor");
    corridor
        .as_object_mut()
        .expect("an object")
        .remove("vertical_orders");
    let body = serde_json::to_vec(&corridor).expect("json");
    let mut args = vec!["solve", "-"];
    args.extend(SMALL);
    let out = lumberjack(&args, Some(&body), &[]);
    assert_eq!(code(&out), 0, "stderr: {}", stderr(&out));
    let v = report(&out);
    assert_eq!(v["advisory"]["separated"], true, "{v}");
    let kinds: Vec<&str> = v["advisory"]["aircraft"]
        .as_array()
        .expect("aircraft")
        .iter()
        .flat_map(|a| a["orders"].as_array().expect("orders"))
        .filter_map(|o| o["kind"].as_str())
        .collect();
    assert!(
        kinds.iter().any(|k| *k == "climb" || *k == "descend"),
        "{kinds:?}"
    );
}

#[test]
fn exit_4_when_the_time_limit_comes_before_any_solution() {
    let scenario = lumberjack(&["scenario", "roundabout", "--aircraft", "20"], None, &[]);
    assert_eq!(code(&scenario), 0, "{}", stderr(&scenario));
    // Generating this rung alone takes about a second; 1 ms cannot see it finish.
    let args = [
        "solve",
        "-",
        "--segments",
        "4",
        "--max-orders",
        "3",
        "--granularity",
        "3",
        "--timeout-s",
        "0.001",
    ];
    let out = lumberjack(&args, Some(&scenario.stdout), &[]);
    assert_eq!(code(&out), 4, "stderr: {}", stderr(&out));
    let v = report(&out);
    assert!(v["cost_g"].is_null(), "{v}");
    assert!(stderr(&out).contains("time limit"), "{}", stderr(&out));
}

#[test]
fn exit_1_when_toulbar2_cannot_be_run() {
    let mut args = vec!["solve", "examples/crossing.json", "--solver", "toulbar2"];
    args.extend(SMALL);
    let out = lumberjack(
        &args,
        None,
        &[("LUMBERJACK_TOULBAR2", "/nonexistent/toulbar2")],
    );
    assert_eq!(code(&out), 1, "stderr: {}", stderr(&out));
    assert!(stderr(&out).contains("toulbar2"), "{}", stderr(&out));
}

/// `bench vertical` (issue 13) on three aircraft over two levels (two of them in conflict): a line for every method on
/// the instance with level changes (exact, sbf-classic, ToulBar2) and for the exact search
/// without them, the per-instance verdict, and the anytime table. Only the shape is checked:
/// the figures are timings, and a method that runs out of time still has its line.
#[test]
fn bench_vertical_reports_every_method_side_by_side() {
    if !toulbar2_installed() {
        return;
    }
    let args = [
        "bench",
        "vertical",
        "--runs",
        "1",
        "--timeout-s",
        "2",
        "--threads",
        "1",
        "--vertical-sizes",
        "3x2",
        "--vertical-disc",
        "2,1,1",
    ];
    let out = lumberjack(&args, None, &[]);
    assert_eq!(code(&out), 0, "stderr: {}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    let line = |start: String| {
        text.lines()
            .find(|l| l.starts_with(&start))
            .unwrap_or_else(|| panic!("no line '{start}' in:\n{text}"))
    };
    assert!(
        line("| instance | method |".into()).contains("| proved optimum |"),
        "{text}"
    );
    for instance in ["Crossing Flows 3, 2 levels", "Roundabout 3, 2 levels"] {
        for method in [
            "exact (1 threads), level changes",
            "sbf-classic, level changes",
            "toulbar2, level changes",
            "exact (1 threads), horizontal only",
        ] {
            let l = line(format!("| {instance} | {method} | "));
            assert_eq!(l.matches(" | ").count(), 7, "8 columns: {l}");
            assert!(l.contains("/1 |"), "runs proved out of 1: {l}");
        }
        line(format!("- {instance}: "));
        for orders in ["with level changes", "horizontal only"] {
            line(format!("| {instance} | {orders} | "));
        }
    }
    assert!(!text.contains("DISAGREE"), "{text}");
    assert!(text.contains("p50 over all 2 runs"), "{text}");
}
