//! Dense traffic (issue 20) against a real server on 127.0.0.1 port 0 and the `solve`
//! command: a 200-aircraft airway grid over five levels streams partial advisories from its
//! first resolved cluster on (each naming every cluster's state, the unresolved ones flying
//! their nominal trajectories), its progress events name their cluster, and what it sends
//! validates against `api/openapi.yaml`; `solve` names the clusters on stderr when it ends
//! without a plan.

use std::collections::BTreeSet;
use std::io::Write;
use std::process::{Command, Stdio};
use std::time::Duration;

use crate::common::*;
use lumberjack::wire::{ClusterStateName, ConflictRequest};
use lumberjack_core::geometry::VectorNm;
use lumberjack_core::model::{ConflictSpec, LevelsSpec, Position};
use lumberjack_core::scenario::{self, Noise};
use serde_json::{json, Value};

/// The dense grid: 200 aircraft, about 60 conflicting pairs, vertical orders on.
fn dense_request(deadline_s: f64) -> Value {
    let mut spec = scenario::airway_grid(200, 180.0, 1, Noise::PAPER);
    spec.levels = Some(LevelsSpec::default());
    let mut request = serde_json::to_value(ConflictRequest::from_spec(&spec)).expect("json");
    request["deadline_s"] = deadline_s.into();
    request
}

fn api_document() -> Value {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/api/openapi.yaml");
    let text = std::fs::read_to_string(path).expect("api/openapi.yaml");
    serde_norway::from_str(&text).expect("valid YAML")
}

/// Validates `instance` against the component schema `name` of the API document.
fn assert_valid(doc: &Value, name: &str, instance: &Value) {
    let root = json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "components": doc["components"],
        "$ref": format!("#/components/schemas/{name}"),
    });
    let v = jsonschema::options()
        .with_draft(jsonschema::Draft::Draft202012)
        .build(&root)
        .expect("the schema compiles");
    let errors: Vec<String> = v.iter_errors(instance).map(|e| e.to_string()).collect();
    assert!(errors.is_empty(), "{name}: {errors:?}");
}

fn states(adv: &Value) -> Vec<(String, Vec<String>)> {
    adv["sector"]["clusters"]
        .as_array()
        .expect("clusters")
        .iter()
        .map(|c| {
            let callsigns = c["callsigns"]
                .as_array()
                .expect("callsigns")
                .iter()
                .map(|s| s.as_str().expect("callsign").to_string())
                .collect();
            (c["state"].as_str().expect("state").to_string(), callsigns)
        })
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_dense_sector_streams_partial_advice_that_names_its_clusters() {
    let _solves = solves().await;
    let app = spawn_app(test_config()).await;
    let request = dense_request(4.0);
    let resp = app.post_stream(&request).await;
    assert_eq!(resp.status(), 200);
    let events = read_events(resp, Duration::from_secs(90)).await;
    assert_eq!(events.last().map(|e| e.event.as_str()), Some("done"));
    let doc = api_document();
    let advisories = advisories(&events);
    let first = advisories.first().expect("an advisory");
    // The first advisory is partial: one cluster resolved, the others still to come.
    assert_eq!(first["sector"]["complete"], false, "{}", first["sector"]);
    assert_eq!(first["separated"], false);
    assert!(!first["losses"].as_array().expect("losses").is_empty());
    assert_valid(&doc, "Advisory", first);
    let clusters = states(first).len();
    assert!(clusters >= 10, "{clusters} clusters");
    let mut resolved_before = 0;
    for adv in &advisories {
        let sector = &adv["sector"];
        let st = states(adv);
        assert_eq!(st.len(), clusters);
        let resolved = st.iter().filter(|(s, _)| s == "resolved").count();
        assert_eq!(sector["resolved"].as_u64(), Some(resolved as u64));
        if sector["complete"] == false {
            assert!(resolved >= 1);
            assert!(
                resolved >= resolved_before,
                "{resolved} after {resolved_before}"
            );
            resolved_before = resolved;
            assert_eq!(adv["separated"], false);
            // The unresolved clusters' aircraft fly their nominal trajectories: no orders.
            let waiting: BTreeSet<&str> = st
                .iter()
                .filter(|(s, _)| s != "resolved")
                .flat_map(|(_, c)| c.iter().map(String::as_str))
                .collect();
            for a in adv["aircraft"].as_array().expect("aircraft") {
                let callsign = a["callsign"].as_str().expect("callsign");
                if waiting.contains(callsign) {
                    assert_eq!(a["orders"].as_array().map_or(0, Vec::len), 0, "{callsign}");
                }
            }
        }
    }
    // Progress names the cluster of each rung.
    let named: Vec<&Value> = events
        .iter()
        .filter(|e| e.event == "progress")
        .map(|e| &e.data["cluster"])
        .collect();
    assert!(!named.is_empty());
    let known: Vec<&str> = ClusterStateName::ALL.iter().map(|s| s.as_str()).collect();
    for c in &named {
        assert!(
            c["id"].as_u64().is_some_and(|id| id < clusters as u64),
            "{c}"
        );
        assert!(known.contains(&c["state"].as_str().expect("state")), "{c}");
        assert!(c["aircraft"].as_u64().is_some_and(|n| n >= 2), "{c}");
    }
    let progress = events
        .iter()
        .find(|e| e.event == "progress")
        .expect("progress");
    assert_valid(&doc, "ProgressEvent", &progress.data);
    // Every cluster state the wire knows is documented.
    let documented: Vec<&str> = doc["components"]["schemas"]["Cluster"]["properties"]["state"]
        ["enum"]
        .as_array()
        .expect("enum")
        .iter()
        .map(|v| v.as_str().expect("name"))
        .collect();
    assert_eq!(documented, known);
}

/// Two far-apart clusters, one of them already in loss at T+0 (two aircraft 2 NM apart at
/// one level): no separated plan exists for it, and `solve` says which clusters held
/// the plan up.
#[test]
fn solve_names_the_clusters_when_it_ends_without_a_plan() {
    let pair = scenario::crossing_flows(2, 1, Noise::NONE);
    let mut spec: ConflictSpec = pair.clone();
    let shifted = |p: Position, dx: f64, dy: f64| match p {
        Position::Plane(q) => Position::Plane(q + VectorNm::new(dx, dy)),
        geo => geo,
    };
    // The crossing's first aircraft twice, 400 NM north, the copy 2 NM to the west of it:
    // closer than the minimum from T+0 on.
    for k in 0..2 {
        let mut a = pair.aircraft[0].clone();
        a.callsign = format!("TRL{k}");
        a.position = shifted(a.position, -2.0 * k as f64, 400.0);
        a.exit = shifted(a.exit, -2.0 * k as f64, 400.0);
        spec.aircraft.push(a);
    }
    let mut request = serde_json::to_value(ConflictRequest::from_spec(&spec)).expect("json");
    request["deadline_s"] = 3.0.into();
    let mut child = Command::new(bin())
        .args(["solve", "-"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the lumberjack binary runs");
    child
        .stdin
        .take()
        .expect("stdin")
        .write_all(request.to_string().as_bytes())
        .expect("writes the request");
    let out = child.wait_with_output().expect("ends");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{stderr}");
    assert!(matches!(out.status.code(), Some(3 | 4)), "{stderr}");
    let lines: Vec<&str> = stderr
        .lines()
        .filter(|l| l.contains(": cluster "))
        .collect();
    assert_eq!(lines.len(), 2, "{stderr}");
    assert!(lines.iter().any(|l| l.contains("TRL0 TRL1")), "{stderr}");
    assert!(lines.iter().all(|l| l.contains("aircraft (")), "{stderr}");
    let report: Value = serde_json::from_slice(&out.stdout).expect("JSON report");
    assert_eq!(report["clusters"].as_array().map_or(0, Vec::len), 2);
}
