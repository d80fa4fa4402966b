//! `api/openapi.yaml` is kept true: its schemas compile (JSON Schema 2020-12, local `$ref`s
//! resolved against the document's `components`), real responses of a running server
//! validate against them (every event payload by its event's schema), every status and
//! content type the server answered is documented for its operation, and the document's
//! paths are exactly the router's.

use std::collections::{BTreeSet, HashMap};
use std::time::Duration;

use crate::common::*;
use eventsource_stream::Eventsource;
use lumberjack::service::routes::ROUTES;
use lumberjack::service::Config;
use serde_json::{json, Value};

fn document() -> Value {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/api/openapi.yaml");
    let text = std::fs::read_to_string(path).expect("api/openapi.yaml");
    serde_norway::from_str(&text).expect("valid YAML")
}

/// A validator per component schema. Each is compiled from a root document that holds the
/// components and refers to one of them, so that `#/components/schemas/...` resolves.
struct Schemas {
    validators: HashMap<String, jsonschema::Validator>,
}

impl Schemas {
    fn new(doc: &Value) -> Self {
        let names = doc["components"]["schemas"].as_object().expect("schemas");
        let validators = names
            .keys()
            .map(|name| {
                let root = json!({
                    "$schema": "https://json-schema.org/draft/2020-12/schema",
                    "components": doc["components"],
                    "$ref": format!("#/components/schemas/{name}"),
                });
                let v = jsonschema::options()
                    .with_draft(jsonschema::Draft::Draft202012)
                    .build(&root)
                    .unwrap_or_else(|e| panic!("schema {name} does not compile: {e}"));
                (name.clone(), v)
            })
            .collect();
        Self { validators }
    }

    fn errors(&self, name: &str, instance: &Value) -> Vec<String> {
        let v = self
            .validators
            .get(name)
            .unwrap_or_else(|| panic!("no schema {name}"));
        v.iter_errors(instance)
            .map(|e| format!("{e} (at {})", e.instance_path))
            .collect()
    }

    fn check(&self, name: &str, instance: &Value) {
        let errors = self.errors(name, instance);
        assert!(
            errors.is_empty(),
            "{name} does not validate:\n{}\n{instance:#}",
            errors.join("\n")
        );
    }
}

/// Every (method, path template, status, media type) the server answered.
#[derive(Default)]
struct Seen(BTreeSet<(String, String, u16, String)>);

impl Seen {
    fn record(&mut self, method: &str, template: &str, resp: &reqwest::Response) {
        let ct = resp
            .headers()
            .get("content-type")
            .map(|v| {
                v.to_str()
                    .unwrap()
                    .split(';')
                    .next()
                    .unwrap()
                    .trim()
                    .to_string()
            })
            .unwrap_or_default();
        self.0.insert((
            method.to_lowercase(),
            template.to_string(),
            resp.status().as_u16(),
            ct,
        ));
    }

    /// Each answer is documented: the status under the operation's responses, and the media
    /// type under that response's content (none for 204).
    fn assert_documented(&self, doc: &Value) {
        for (method, template, status, ct) in &self.0 {
            let op = &doc["paths"][template][method];
            assert!(op.is_object(), "{method} {template} is not in the document");
            let resp = &op["responses"][status.to_string()];
            assert!(
                resp.is_object(),
                "{method} {template} answered {status}, which is not documented"
            );
            if *status == 204 {
                assert!(resp["content"].is_null());
            } else {
                assert!(
                    resp["content"][ct].is_object(),
                    "{method} {template} {status} answered {ct}, documented: {}",
                    resp["content"]
                );
            }
        }
    }
}

#[test]
fn every_component_schema_compiles() {
    let doc = document();
    assert_eq!(doc["openapi"], "3.1.0");
    let s = Schemas::new(&doc);
    assert!(s.validators.len() >= 15);
    // They do reject: a wrong enum value, a missing field, a wrong type behind a `$ref`.
    assert!(!s
        .errors(
            "DoneEvent",
            &json!({"reason": "bored", "elapsed_ms": 1, "advisories": 0})
        )
        .is_empty());
    assert!(!s
        .errors("DoneEvent", &json!({"reason": "deadline", "elapsed_ms": 1}))
        .is_empty());
    let state = json!({
        "id": "a", "state": "done", "elapsed_ms": 1, "deadline_s": 1.0, "advisories": 0,
        "best": null, "done": {"reason": "deadline", "elapsed_ms": "late", "advisories": 0}
    });
    assert!(!s.errors("ConflictState", &state).is_empty());
}

/// The `enum:` of a property of a component schema, without `null` (nullability is the
/// schema's `type`, not a value of the enum).
fn documented_enum(doc: &Value, schema: &str, property: &str) -> Vec<String> {
    let list = &doc["components"]["schemas"][schema]["properties"][property]["enum"];
    let list = list
        .as_array()
        .unwrap_or_else(|| panic!("{schema}.{property} has no enum"));
    list.iter()
        .filter(|v| !v.is_null())
        .map(|v| v.as_str().expect("a string").to_string())
        .collect()
}

/// The serde names of every variant, in order.
fn serde_names<T: serde::Serialize>(all: &[T]) -> Vec<String> {
    all.iter()
        .map(|v| match serde_json::to_value(v).unwrap() {
            Value::String(s) => s,
            other => panic!("not a name: {other}"),
        })
        .collect()
}

/// Every variant of every wire enum is documented, and the document allows nothing else:
/// how a solve ended (`done`), what happened to a discretisation and why it was abandoned
/// (`progress`).
#[test]
fn every_variant_of_every_wire_enum_is_documented() {
    use lumberjack::wire::{
        AbandonReason, AlternativeLabel, DoneReason, FuelModelName, ModelSourceName, OrderKindName,
        ProducerName, ProgressPhase, RefusedCheck, RefusedDto, RefusedSource, SolverName,
        TurnDirection,
    };
    let doc = document();
    let labels = doc["components"]["schemas"]["AlternativeLabel"]["enum"].clone();
    assert_eq!(
        labels,
        json!(serde_names(AlternativeLabel::ALL)),
        "AlternativeLabel: api/openapi.yaml against the wire enum"
    );
    for (schema, property, names) in [
        ("DoneEvent", "reason", serde_names(DoneReason::ALL)),
        ("ProgressEvent", "phase", serde_names(ProgressPhase::ALL)),
        ("ProgressEvent", "reason", serde_names(AbandonReason::ALL)),
        (
            "PerformanceModel",
            "source",
            serde_names(ModelSourceName::ALL),
        ),
        (
            "PerformanceModel",
            "fuel_model",
            serde_names(FuelModelName::ALL),
        ),
        ("Order", "kind", serde_names(OrderKindName::ALL)),
        ("ConflictRequest", "solver", serde_names(SolverName::ALL)),
        ("Advisory", "solver", serde_names(ProducerName::ALL)),
        ("Order", "turn_direction", serde_names(TurnDirection::ALL)),
        (
            "TrialOrder",
            "turn_direction",
            serde_names(TurnDirection::ALL),
        ),
        ("WarningEvent", "source", serde_names(RefusedSource::ALL)),
        ("WarningEvent", "check", serde_names(RefusedCheck::ALL)),
    ] {
        assert_eq!(
            documented_enum(&doc, schema, property),
            names,
            "{schema}.{property}: api/openapi.yaml against the wire enum"
        );
    }
    // And each documented value validates, null only where the schema says so.
    let s = Schemas::new(&doc);
    let progress = |phase: &str, reason: Value| {
        json!({"phase": phase, "discretisation": {"segments": 1, "max_orders": 1,
               "granularity": 1}, "elapsed_ms": 0, "trajectories": [], "nodes": 0,
               "compat_checks": 0, "improved": false, "reason": reason, "bound": null})
    };
    for r in AbandonReason::ALL {
        s.check("ProgressEvent", &progress("abandoned", json!(r.as_str())));
    }
    for p in ProgressPhase::ALL {
        s.check("ProgressEvent", &progress(p.as_str(), Value::Null));
    }
    // A bound validates, and a negative gap does not.
    let mut bounded = progress("bounded", Value::Null);
    bounded["bound"] = json!({"discretisation": {"segments": 1, "max_orders": 1,
        "granularity": 1}, "lower_bound_g": 900, "floor_g": 800, "best_cost_g": 1000,
        "gap_g": 100, "gap": 0.5});
    s.check("ProgressEvent", &bounded);
    bounded["bound"]["gap"] = json!(-0.1);
    assert!(!s.errors("ProgressEvent", &bounded).is_empty());
    for r in DoneReason::ALL {
        let done = json!({"reason": r.as_str(), "elapsed_ms": 1, "advisories": 0});
        s.check("DoneEvent", &done);
    }
    for (check, (source, seq)) in RefusedCheck::ALL.iter().zip(
        [
            (RefusedSource::Search, None),
            (RefusedSource::Store, Some(3)),
        ]
        .into_iter()
        .cycle(),
    ) {
        let warning = RefusedDto {
            source,
            seq,
            solver: Some(ProducerName::Exact),
            cost_g: 1000,
            extra_fuel_kg: 1.0,
            separated: true,
            check: *check,
            message: "why".into(),
            elapsed_ms: 12,
        };
        s.check(
            "WarningEvent",
            &serde_json::to_value(&warning).expect("json"),
        );
    }
}

#[test]
fn the_request_schema_agrees_with_the_parser() {
    let doc = document();
    let s = Schemas::new(&doc);
    for e in lumberjack::examples::EXAMPLES {
        let v: Value = serde_json::from_str(e.json).unwrap();
        s.check("ConflictRequest", &v);
        assert!(lumberjack::wire::parse_conflict(e.json.as_bytes()).is_ok());
    }
    // Both refuse unknown fields, at every level, and a missing `aircraft`.
    let mut unknown = example("crossing", 2.0);
    unknown["aircraft"][0]["wingspan_m"] = json!(35);
    let mut zone = example("crossing", 2.0);
    zone["forbidden_zones"] = json!([{
        "polygon": [{"x_nm": 0, "y_nm": 0}, {"x_nm": 1, "y_nm": 0}, {"x_nm": 0, "y_nm": 1}],
        "height_ft": 3
    }]);
    let mut perf = example("crossing", 2.0);
    perf["aircraft"][0]["performance"] = json!({
        "min_speed_kt": 300, "max_speed_kt": 480, "cruise_speed_kt": 450, "accel_kt_per_s": 0.5,
        "decel_kt_per_s": 0.8, "cruise_fuel_kg_per_s": 0.7, "ceiling_ft": 41000
    });
    let mut top = example("crossing", 2.0);
    top["priority"] = json!(1);
    let mut route = real_traffic();
    route["aircraft"][0]["route"][0]["altitude_ft"] = json!(36000);
    let mut wind = real_traffic();
    wind["wind"][1]["gusts_kt"] = json!(20);
    let mut exit = real_traffic();
    exit["aircraft"][0]["exit"]["fix_type"] = json!("vor");
    for bad in [
        unknown,
        zone,
        perf,
        top,
        route,
        wind,
        exit,
        json!({"separation_nm": 5}),
    ] {
        assert!(
            !s.errors("ConflictRequest", &bad).is_empty(),
            "schema accepts {bad}"
        );
        let parsed = lumberjack::wire::parse_conflict(bad.to_string().as_bytes());
        assert!(parsed.is_err(), "parser accepts {bad}");
    }
}

/// Every name's limit is written in the schema, and the schema and the service agree on it
/// (issue 22): at the limit both accept, one past it both refuse, and the service names the
/// field. Callsigns are trimmed once, on arrival, and the trimmed one is used everywhere.
#[test]
fn the_name_limits_are_the_schemas() {
    let doc = document();
    let s = Schemas::new(&doc);
    let limits = lumberjack_core::model::Limits::default();
    let parse = |v: &Value| {
        lumberjack::wire::parse_request(v.to_string().as_bytes(), 20.0, &limits)
            .map(|p| (p.request, p.conflict))
    };
    type Edit = fn(&mut Value, Value);
    let zone = |v: &mut Value, name: Value| {
        v["forbidden_zones"] = json!([{"name": name, "polygon": [
            {"x_nm": 50, "y_nm": 50}, {"x_nm": 60, "y_nm": 50}, {"x_nm": 55, "y_nm": 60}]}]);
    };
    let cases: [(Edit, &[Value], &[Value], &str); 4] = [
        (
            |v, x| v["aircraft"][0]["callsign"] = x,
            &[json!("AFR1234567"), json!(" AFR1 "), json!("\tAFR1")],
            &[
                json!("AFR12345678"),
                json!("AF R1"),
                json!(""),
                json!(format!("{}A", " ".repeat(64))),
            ],
            "/aircraft/0/callsign",
        ),
        (
            |v, x| v["aircraft"][0]["type"] = x,
            &[json!("C172"), json!("ZZZZ"), json!("A3")],
            &[
                json!(""),
                json!("A"),
                json!("a320"),
                json!("A3200"),
                json!(" A320"),
                json!("X".repeat(5000)),
            ],
            "/aircraft/0/type",
        ),
        (
            |v, x| v["aircraft"][1]["exit"]["name"] = x,
            &[json!("ABCDEFGHIJKL"), json!(" lumar ")],
            &[
                json!("ABCDEFGHIJKLM"),
                json!(""),
                json!("LU-MAR"),
                json!(format!("{}A", " ".repeat(64))),
            ],
            "/aircraft/1/exit/name",
        ),
        (
            zone,
            &[json!("R".repeat(32)), json!("LF-R 45 A")],
            &[json!("R".repeat(33)), json!(""), json!("   ")],
            "/forbidden_zones/0/name",
        ),
    ];
    for (edit, good, bad, pointer) in cases {
        for x in good {
            let mut v = example("crossing", 2.0);
            edit(&mut v, x.clone());
            assert!(
                s.errors("ConflictRequest", &v).is_empty(),
                "schema refuses {x}"
            );
            assert!(
                parse(&v).is_ok(),
                "service refuses {x}: {:?}",
                parse(&v).err()
            );
        }
        for x in bad {
            let mut v = example("crossing", 2.0);
            edit(&mut v, x.clone());
            assert!(
                !s.errors("ConflictRequest", &v).is_empty(),
                "schema accepts {x}"
            );
            let e = parse(&v).expect_err("service accepts a bad name");
            assert_eq!(e.field().pointer, pointer, "{x}: {e}");
        }
    }
    let mut padded = example("crossing", 2.0);
    padded["aircraft"][0]["callsign"] = json!("  AFR123 ");
    let (req, conflict) = parse(&padded).expect("a padded callsign is taken");
    assert_eq!(req.aircraft[0].callsign, "AFR123");
    assert_eq!(conflict.aircraft[0].callsign, "AFR123");
}

/// A request with every field of real traffic: wind layers, ground speed and track, a
/// route with a named point, a named exit, a climb, a locked aircraft.
fn real_traffic() -> Value {
    json!({
        "wind": [{"base_ft": 0, "from_deg": 250, "speed_kt": 40},
                 {"base_ft": 36000, "from_deg": 270, "speed_kt": 80}],
        "aircraft": [
            {"callsign": "SWR12A", "type": "A320", "position": {"x_nm": -40, "y_nm": 0},
             "altitude_ft": 35000, "ground_speed_kt": 480, "track_deg": 92,
             "route": [{"name": "TOP", "x_nm": 0, "y_nm": 2}],
             "exit": {"name": "LUMAR", "x_nm": 40, "y_nm": 0},
             "vertical_rate_fpm": 1500, "cleared_level_ft": 37000},
            {"callsign": "DLH9Y", "type": "B39M", "position": {"x_nm": 0, "y_nm": -40},
             "altitude_ft": 36000, "speed_kt": 440, "manoeuvrable": false,
             "exit": {"x_nm": 0, "y_nm": 40}}
        ]
    })
}

#[test]
fn the_new_fields_are_in_the_schemas() {
    let doc = document();
    let s = Schemas::new(&doc);
    let req = real_traffic();
    s.check("ConflictRequest", &req);
    let parsed = lumberjack::wire::parse_conflict(req.to_string().as_bytes()).unwrap();
    parsed
        .to_conflict(&lumberjack_core::model::Limits::default())
        .unwrap();
    // A uniform wind is one object.
    let mut uniform = req.clone();
    uniform["wind"] = json!({"from_deg": 270, "speed_kt": 60});
    s.check("ConflictRequest", &uniform);
    // Neither speed: the schema refuses it (the core does too, with a pointer).
    let mut no_speed = req.clone();
    no_speed["aircraft"][0]
        .as_object_mut()
        .unwrap()
        .remove("ground_speed_kt");
    assert!(!s.errors("ConflictRequest", &no_speed).is_empty());
    // A best-effort advisory and its losses.
    let point = json!({"t_s": 0, "x_nm": 0, "y_nm": 0, "speed_kt": 450, "heading_deg": 90,
                       "alt_ft": 35000, "vertical_rate_fpm": 0, "ground_speed_kt": 450,
                       "track_deg": 90, "buffer_nm": 0.0, "vertical_band": null});
    let order = json!({"t_s": 60, "at": "2026-12-15T12:01:00.000Z", "kind": "direct", "turn_direction": null, "turn_deg": null,
                       "heading_deg": 92, "speed_kt": 450, "speed_change_pct": null,
                       "waypoint": "TOP", "level_ft": null, "vertical_rate_fpm": null,
                       "text": "AFR1 PROCEED DIRECT TOP"});
    // Vertical resolution (issue 13): a climb order, and the request's new fields.
    let climb = json!({"t_s": 0, "at": "2026-12-15T12:00:00.000Z", "kind": "climb", "turn_direction": null, "turn_deg": null,
                       "heading_deg": null, "speed_kt": null, "speed_change_pct": null,
                       "waypoint": null, "level_ft": 37000, "vertical_rate_fpm": 1039,
                       "text": "AFR1 CLIMB TO FL370"});
    assert!(
        s.errors("Order", &climb).is_empty(),
        "{:?}",
        s.errors("Order", &climb)
    );
    let mut vertical = example("head-on", 2.0);
    vertical["levels"] = json!({"min_ft": 31000, "max_ft": 39000, "semicircular": false});
    vertical["order_weights"] = json!({"climb": 10, "descend": 10, "turn": 0});
    vertical["vertical_orders"] = json!(true);
    vertical["forbidden_zones"] = json!([{"name": "R1", "floor_ft": 20000, "ceiling_ft": 36000,
        "polygon": [{"x_nm": -5, "y_nm": 10}, {"x_nm": 5, "y_nm": 10}, {"x_nm": 0, "y_nm": 20}]}]);
    assert!(
        s.errors("ConflictRequest", &vertical).is_empty(),
        "{:?}",
        s.errors("ConflictRequest", &vertical)
    );
    assert!(lumberjack::wire::parse_conflict(vertical.to_string().as_bytes()).is_ok());
    let aircraft = |cs: &str| {
        json!({"callsign": cs, "performance_model": {"source": "type", "model": "A320",
                   "fuel_model": "tables", "fuel_source": "openap 2.6.2 FuelFlow('A320').enroute",
                   "mass_kg": 60300, "mass_source": "reference"},
               "fuel_kg": 1, "extra_fuel_kg": 0, "exit_t_s": 600, "orders": [order],
               "trajectory": [point]})
    };
    let mut adv = json!({"seq": 1, "elapsed_ms": 3, "emitted_at": "2026-12-15T12:00:00.003Z",
        "assumptions": {"reaction_s": 10, "execution_delay_s": 10, "bank_deg": 25,
                        "earliest_order_s": 31, "state_time": "2026-12-15T12:00:00.000Z"},
        "solver": "exact",
        "discretisation": {"segments": 1, "max_orders": 1, "granularity": 1},
        "proven_optimal": false, "cost_g": 1000, "total_fuel_kg": 2, "extra_fuel_kg": 0,
        "min_separation_nm": 3.0, "min_separation_flown_nm": 3.0, "separated": false,
        "losses": [{"pair": ["AFR1", "AFR2"], "from_s": 0, "to_s": 95.5,
                    "min_separation_nm": 3.0}],
        "aircraft": [aircraft("AFR1"), aircraft("AFR2")]});
    s.check("Advisory", &adv);
    // The idealised world's assumptions are nulls.
    adv["assumptions"]["reaction_s"] = Value::Null;
    adv["assumptions"]["bank_deg"] = Value::Null;
    s.check("Advisory", &adv);
    adv["aircraft"][0]["orders"][0]
        .as_object_mut()
        .unwrap()
        .remove("at");
    assert!(
        !s.errors("Advisory", &adv).is_empty(),
        "an order has its at"
    );
    adv["aircraft"][0]["orders"][0]["at"] = json!("2026-12-15T12:01:00.000Z");
    adv["losses"][0].as_object_mut().unwrap().remove("from_s");
    assert!(!s.errors("Advisory", &adv).is_empty());
    adv["losses"] = json!([]);
    adv["aircraft"][0]["orders"][0]["kind"] = json!("direct_to_exit");
    assert!(
        !s.errors("Advisory", &adv).is_empty(),
        "the old kind is gone"
    );
    adv["aircraft"][0]["orders"][0]["kind"] = json!("direct");
    adv["aircraft"][0]["trajectory"][0]
        .as_object_mut()
        .unwrap()
        .remove("alt_ft");
    assert!(!s.errors("Advisory", &adv).is_empty());
    // The motion rule is written out for a client to replay.
    let description = doc["info"]["description"].as_str().unwrap();
    for needle in [
        "p(t) = P0 + h * (v0 * dt + a * dt^2 / 2) / 3600 + w * dt / 3600",
        "mid-point altitude",
        "level",
    ] {
        assert!(description.contains(needle), "{needle}");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_documents_paths_are_the_routers() {
    let doc = document();
    let methods = ["get", "post", "put", "delete", "patch", "head", "options"];
    let documented: BTreeSet<(String, String)> = doc["paths"]
        .as_object()
        .unwrap()
        .iter()
        .flat_map(|(path, item)| {
            methods
                .iter()
                .filter(|m| item.get(**m).is_some())
                .map(move |m| (m.to_uppercase(), path.clone()))
        })
        .collect();
    let routed: BTreeSet<(String, String)> = ROUTES
        .iter()
        .map(|(m, p)| (m.to_string(), p.to_string()))
        .collect();
    assert_eq!(
        documented, routed,
        "api/openapi.yaml and the router disagree"
    );

    // And the router really serves each of them (not its fallback, not 405).
    let app = spawn_app(test_config()).await;
    for (method, path) in &documented {
        let url = app.url(
            &path
                .replace("{id}", "unknown")
                .replace("{name}", "crossing"),
        );
        let resp = app
            .client
            .request(method.parse().unwrap(), url)
            .header("content-type", "text/plain")
            .send()
            .await
            .unwrap();
        assert_ne!(resp.status(), 405, "{method} {path}");
        let body = resp.text().await.unwrap();
        assert!(
            !body.contains("no route for"),
            "{method} {path} fell through to the fallback"
        );
    }
}

async fn check_events(s: &Schemas, resp: reqwest::Response) -> Vec<Received> {
    let events = read_events(resp, Duration::from_secs(5)).await;
    for e in &events {
        let schema = match e.event.as_str() {
            "advisory" => "Advisory",
            "progress" => "ProgressEvent",
            "done" => "DoneEvent",
            "error" => "ErrorEvent",
            "warning" => "WarningEvent",
            "alternative" => "AlternativeEvent",
            other => panic!("undocumented event {other}"),
        };
        s.check(schema, &e.data);
    }
    events
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn real_responses_validate_against_their_schemas() {
    let _solves = solves().await;
    let doc = document();
    let s = Schemas::new(&doc);
    let mut seen = Seen::default();
    let app = spawn_app(Config {
        max_concurrent_solves: 1,
        body_limit_bytes: 4096,
        ..test_config()
    })
    .await;
    const CONFLICTS: &str = "/v1/conflicts";
    const ONE: &str = "/v1/conflicts/{id}";
    const EVENTS: &str = "/v1/conflicts/{id}/events";

    // 201 and a running state, then 503 while it runs.
    let resp = app.post(&example("crossing", 1.0)).await;
    seen.record("post", CONFLICTS, &resp);
    assert_eq!(resp.status(), 201);
    let created: Value = resp.json().await.unwrap();
    s.check("Created", &created);
    assert_eq!(created["warnings"], json!([]));
    let self_url = app.url(created["links"]["self"].as_str().unwrap());
    let events_url = app.url(created["links"]["events"].as_str().unwrap());
    let resp = app.client.get(&self_url).send().await.unwrap();
    seen.record("get", ONE, &resp);
    let state: Value = resp.json().await.unwrap();
    assert_eq!(state["state"], "running");
    s.check("ConflictState", &state);
    let busy = app.post(&conflict_free()).await;
    seen.record("post", CONFLICTS, &busy);
    assert_eq!(busy.status(), 503);
    assert!(busy.headers().contains_key("retry-after"));
    s.check("Problem", &busy.json().await.unwrap());

    // Its events, live, then its final state.
    let resp = app.client.get(&events_url).send().await.unwrap();
    seen.record("get", EVENTS, &resp);
    let events = check_events(&s, resp).await;
    assert!(
        events.iter().any(|e| e.event == "advisory")
            && events.iter().any(|e| e.event == "progress")
    );
    // Finished discretisations carry their bound, never with a negative gap.
    let bounds: Vec<&Value> = events
        .iter()
        .filter(|e| e.event == "progress" && !e.data["bound"].is_null())
        .map(|e| &e.data["bound"])
        .collect();
    assert!(!bounds.is_empty(), "no progress event carried a bound");
    for b in &bounds {
        assert!(b["gap_g"].as_i64().unwrap() >= 0 && b["gap"].as_f64().unwrap() >= 0.0);
        assert!(b["lower_bound_g"].as_i64() <= b["best_cost_g"].as_i64());
    }
    let resp = app.client.get(&self_url).send().await.unwrap();
    seen.record("get", ONE, &resp);
    let state: Value = resp.json().await.unwrap();
    assert_eq!(state["state"], "done");
    s.check("ConflictState", &state);
    assert!(state["bound"]["gap"].as_f64().unwrap() >= 0.0, "{state}");
    assert_eq!(state["bound"]["best_cost_g"], state["best"]["cost_g"]);
    let resp = app.client.delete(&self_url).send().await.unwrap();
    seen.record("delete", ONE, &resp);
    assert_eq!(resp.status(), 204);
    let resp = app
        .client
        .get(&events_url)
        .header("last-event-id", "x")
        .send()
        .await
        .unwrap();
    seen.record("get", EVENTS, &resp);
    s.check("Problem", &resp.json().await.unwrap());

    // POST streams: no pair to measure (null minimum), and positions in WGS84.
    for request in [conflict_free(), example("crossing-geo", 1.0)] {
        let resp = app.post_stream(&request).await;
        seen.record("post", CONFLICTS, &resp);
        assert_eq!(resp.status(), 200);
        let events = check_events(&s, resp).await;
        assert_eq!(events.last().unwrap().event, "done");
    }

    // The what-if probe: an answer with its completion, and a trial it refuses.
    const PROBE: &str = "/v1/probe";
    let with_orders = |orders: Value| json!({"conflict": example("head-on", 1.0), "orders": orders, "complete": true});
    let unknown = json!([{"callsign": "NOPE", "orders": [{"t_s": 60, "kind": "direct"}]}]);
    for (body, status) in [(with_orders(json!([])), 200), (with_orders(unknown), 422)] {
        let resp = app
            .client
            .post(app.url(PROBE))
            .json(&body)
            .send()
            .await
            .unwrap();
        seen.record("post", PROBE, &resp);
        assert_eq!(resp.status(), status);
        let schema = if status == 200 {
            "ProbeResult"
        } else {
            "Problem"
        };
        s.check(schema, &resp.json().await.unwrap());
    }

    // Problems.
    let post_raw = |body: &'static [u8], ct: &'static str| {
        app.client
            .post(app.url(CONFLICTS))
            .header("content-type", ct)
            .body(body)
            .send()
    };
    let mut bad = example("crossing", 1.0);
    bad["aircraft"][0]["speed_kt"] = json!(-5);
    let bad = serde_json::to_vec(&bad).unwrap();
    let big: &'static [u8] = Box::leak(vec![b' '; 5000].into_boxed_slice());
    let bad: &'static [u8] = Box::leak(bad.into_boxed_slice());
    for (body, ct, status) in [
        (&b"{\"aircraft\": ["[..], "application/json", 400),
        (&b"{}"[..], "text/plain", 415),
        (big, "application/json", 413),
        (bad, "application/json", 422),
    ] {
        let resp = post_raw(body, ct).await.unwrap();
        seen.record("post", CONFLICTS, &resp);
        assert_eq!(resp.status(), status);
        s.check("Problem", &resp.json().await.unwrap());
    }
    for (template, url) in [
        (ONE, "/v1/conflicts/unknown"),
        (EVENTS, "/v1/conflicts/unknown/events"),
        ("/v1/examples/{name}", "/v1/examples/unknown"),
    ] {
        let resp = app.client.get(app.url(url)).send().await.unwrap();
        seen.record("get", template, &resp);
        assert_eq!(resp.status(), 404);
        s.check("Problem", &resp.json().await.unwrap());
    }
    let resp = app
        .client
        .delete(app.url("/v1/conflicts/unknown"))
        .send()
        .await
        .unwrap();
    seen.record("delete", ONE, &resp);
    s.check("Problem", &resp.json().await.unwrap());
    // Outside the document: an unknown route and a wrong method are problems too.
    for resp in [
        app.client.get(app.url("/nope")).send().await.unwrap(),
        app.client.put(app.url(CONFLICTS)).send().await.unwrap(),
    ] {
        assert!([404, 405].contains(&resp.status().as_u16()));
        s.check("Problem", &resp.json().await.unwrap());
    }

    // Examples.
    let resp = app
        .client
        .get(app.url("/v1/examples"))
        .send()
        .await
        .unwrap();
    seen.record("get", "/v1/examples", &resp);
    let list: Value = resp.json().await.unwrap();
    assert!(!list.as_array().unwrap().is_empty());
    for e in list.as_array().unwrap() {
        s.check("ExampleSummary", e);
        let resp = app
            .client
            .get(app.url(&format!("/v1/examples/{}", e["name"].as_str().unwrap())))
            .send()
            .await
            .unwrap();
        seen.record("get", "/v1/examples/{name}", &resp);
        s.check("ConflictRequest", &resp.json().await.unwrap());
    }

    // Operations and the display.
    for path in [
        "/healthz",
        "/readyz",
        "/metrics",
        "/",
        "/assets/app.js",
        "/assets/style.css",
    ] {
        let resp = app.client.get(app.url(path)).send().await.unwrap();
        seen.record("get", path, &resp);
        assert_eq!(resp.status(), 200, "{path}");
    }

    // 401 with a token configured.
    let guarded = spawn_app(Config {
        auth_token: Some("contract-token".into()),
        ..test_config()
    })
    .await;
    for resp in [
        guarded.post(&conflict_free()).await,
        guarded
            .client
            .delete(guarded.url("/v1/conflicts/x"))
            .send()
            .await
            .unwrap(),
    ] {
        let method = if resp.url().path() == CONFLICTS {
            "post"
        } else {
            "delete"
        };
        seen.record(
            method,
            if method == "post" { CONFLICTS } else { ONE },
            &resp,
        );
        assert_eq!(resp.status(), 401);
        assert_eq!(resp.headers()["www-authenticate"], "Bearer");
        s.check("Problem", &resp.json().await.unwrap());
    }

    // 503 from /readyz while draining.
    app.shutdown.drain();
    let resp = app.client.get(app.url("/readyz")).send().await.unwrap();
    seen.record("get", "/readyz", &resp);
    assert_eq!(resp.status(), 503);

    seen.assert_documented(&doc);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_post_stream_is_documented_with_its_location() {
    let _solves = solves().await;
    let doc = document();
    let app = spawn_app(test_config()).await;
    let resp = app.post_stream(&conflict_free()).await;
    let documented =
        &doc["paths"]["/v1/conflicts"]["post"]["responses"]["200"]["headers"]["Location"];
    assert_eq!(documented["required"], true);
    assert!(resp.headers()["location"]
        .to_str()
        .unwrap()
        .starts_with("/v1/conflicts/"));
    let mut events = resp.bytes_stream().eventsource();
    read_until(&mut events, "done", Duration::from_secs(2)).await;
}
