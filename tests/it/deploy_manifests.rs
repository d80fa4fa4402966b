//! `deploy/*.yaml` and the `Dockerfile` agree with the service: the probes point at paths the
//! app really serves with 200, the container port is the one the image exposes and the
//! service listens on, the environment is accepted by the service's own validation, and the
//! grace period and proxy timeouts outlast the longest deadline; the event store shared by
//! the replicas is wired end to end (Secret -> pods and Redis, Service -> StatefulSet), and
//! nothing pins a client to one pod.

use crate::common::*;
use clap::Parser;
use lumberjack::service::{Config, ServeArgs};
use serde_json::Value;

fn manifest(name: &str) -> Value {
    let path = format!("{}/deploy/{name}.yaml", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    serde_norway::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn dockerfile() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/Dockerfile")).expect("Dockerfile")
}

fn container(deployment: &Value) -> &Value {
    let containers = deployment["spec"]["template"]["spec"]["containers"]
        .as_array()
        .expect("containers");
    assert_eq!(containers.len(), 1);
    &containers[0]
}

/// The variables set to a literal `value` (those filled by the downward API are
/// [`env_from_resources`]).
/// A key of a Secret of deploy/ (its `stringData`).
fn secret_value(name: &str, key: &str) -> String {
    let file = match name {
        "lumberjack-event-store" => "event-store-secret",
        "lumberjack-auth-tokens" => "auth-tokens-secret",
        other => panic!("no Secret {other} in deploy/"),
    };
    let secret = manifest(file);
    assert_eq!(secret["kind"], "Secret");
    assert_eq!(secret["metadata"]["name"], name, "{file}");
    secret["stringData"][key]
        .as_str()
        .unwrap_or_else(|| panic!("Secret {name} has no {key}"))
        .to_string()
}

/// The container's environment, with `secretKeyRef`s resolved from deploy/'s Secret.
fn env_of(c: &Value) -> Vec<(String, String)> {
    c["env"]
        .as_array()
        .map(|e| {
            e.iter()
                .filter_map(|v| {
                    let name = v["name"].as_str().unwrap().to_string();
                    let secret = &v["valueFrom"]["secretKeyRef"];
                    // Values from the pod itself (its memory limit) are not in the manifests.
                    let value = match secret["name"].as_str() {
                        Some(s) => secret_value(s, secret["key"].as_str().unwrap()),
                        None => v["value"].as_str()?.to_string(),
                    };
                    Some((name, value))
                })
                .collect()
        })
        .unwrap_or_default()
}

/// The longest deadline a request may have, as the deployment configures it.
fn deadline_max_s(deployment: &Value) -> f64 {
    env_of(container(deployment))
        .iter()
        .find(|(k, _)| k == "LUMBERJACK_DEADLINE_MAX_S")
        .map_or(Config::default().deadline_max_s, |(_, v)| {
            v.parse().unwrap()
        })
}

#[test]
fn each_manifest_is_one_resource_of_its_kind() {
    for (file, kind) in [
        ("deployment", "Deployment"),
        ("service", "Service"),
        ("hpa", "HorizontalPodAutoscaler"),
        ("pdb", "PodDisruptionBudget"),
        ("ingress", "Ingress"),
    ] {
        let m = manifest(file);
        assert_eq!(m["kind"], kind, "{file}");
        assert_eq!(m["metadata"]["name"], "lumberjack", "{file}");
    }
    for (file, kind, name) in [
        ("redis-statefulset", "StatefulSet", "lumberjack-redis"),
        ("redis-service", "Service", "lumberjack-redis"),
        ("event-store-secret", "Secret", "lumberjack-event-store"),
        ("auth-tokens-secret", "Secret", "lumberjack-auth-tokens"),
    ] {
        let m = manifest(file);
        assert_eq!(m["kind"], kind, "{file}");
        assert_eq!(m["metadata"]["name"], name, "{file}");
    }
}

/// `redis://[:PASSWORD@]HOST:PORT[/DB]` into its password, host and port.
fn redis_url_parts(url: &str) -> (Option<String>, String, u64) {
    let rest = url.strip_prefix("redis://").expect("a redis:// URL");
    let (auth, host_port) = match rest.rsplit_once('@') {
        Some((a, h)) => (Some(a.trim_start_matches(':').to_string()), h),
        None => (None, rest),
    };
    let host_port = host_port.split('/').next().unwrap();
    let (host, port) = host_port.rsplit_once(':').expect("a port");
    (auth, host.to_string(), port.parse().unwrap())
}

#[test]
fn the_replicas_share_the_event_store_of_deploy() {
    let d = manifest("deployment");
    let c = container(&d);
    let store = &c["env"]
        .as_array()
        .unwrap()
        .iter()
        .find(|v| v["name"] == "LUMBERJACK_EVENT_STORE")
        .expect("the pods are given the event store")["valueFrom"]["secretKeyRef"];
    assert_eq!(
        store["name"], "lumberjack-event-store",
        "the URL comes from the Secret"
    );
    let url = secret_value("lumberjack-event-store", store["key"].as_str().unwrap());
    let (password, host, port) = redis_url_parts(&url);

    let svc = manifest("redis-service");
    assert_eq!(
        host, svc["metadata"]["name"],
        "the URL names the Redis Service"
    );
    let sp = &svc["spec"]["ports"][0];
    assert_eq!(sp["port"].as_u64(), Some(port), "and its port");

    let sts = manifest("redis-statefulset");
    assert_eq!(sts["spec"]["serviceName"], svc["metadata"]["name"]);
    let labels = &sts["spec"]["template"]["metadata"]["labels"];
    for (k, v) in svc["spec"]["selector"].as_object().unwrap() {
        assert_eq!(&labels[k], v, "the Service selects the Redis pod");
    }
    let redis = container(&sts);
    let cport = redis["ports"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == sp["targetPort"])
        .expect("the Service's target port");
    assert_eq!(cport["containerPort"].as_u64(), Some(port));
    let args: Vec<&str> = redis["args"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a.as_str().unwrap())
        .collect();
    let arg = |flag: &str| {
        args.iter()
            .position(|a| *a == flag)
            .and_then(|i| args.get(i + 1))
            .copied()
    };
    // A store restart keeps what the replicas wrote.
    assert_eq!(arg("--appendonly"), Some("yes"));
    assert!(
        sts["spec"]["volumeClaimTemplates"][0]["metadata"]["name"]
            == redis["volumeMounts"][0]["name"]
            && redis["volumeMounts"][0]["mountPath"] == "/data",
        "the append-only file is on the claimed volume"
    );
    // Keys are never evicted behind a running solve's back (they expire on their own).
    assert_eq!(arg("--maxmemory-policy"), Some("noeviction"));
    // The password Redis requires is the one in the pods' URL.
    assert_eq!(arg("--requirepass"), Some("$(REDIS_PASSWORD)"));
    let redis_env = env_of(redis);
    let required = &redis_env
        .iter()
        .find(|(k, _)| k == "REDIS_PASSWORD")
        .expect("REDIS_PASSWORD")
        .1;
    assert_eq!(password.as_deref(), Some(required.as_str()));
}

#[test]
fn nothing_pins_a_client_to_one_pod() {
    let svc = manifest("service");
    let affinity = svc["spec"]["sessionAffinity"].as_str().unwrap_or("None");
    assert_eq!(affinity, "None", "Service sessionAffinity");
    let ing = manifest("ingress");
    let annotations = ing["metadata"]["annotations"].as_object().unwrap();
    for key in annotations.keys() {
        assert!(
            !key.contains("affinity") && !key.contains("upstream-hash-by"),
            "the Ingress pins clients: {key}"
        );
    }
}

#[test]
fn ports_agree_between_the_image_the_pod_and_the_service() {
    let d = manifest("deployment");
    let c = container(&d);
    let ports = c["ports"].as_array().unwrap();
    let http = ports
        .iter()
        .find(|p| p["name"] == "http")
        .expect("a port named http");
    let port = http["containerPort"].as_u64().unwrap();
    assert_eq!(port, 8080);

    let docker = dockerfile();
    let exposed: Vec<u64> = docker
        .lines()
        .filter_map(|l| l.trim().strip_prefix("EXPOSE "))
        .flat_map(|l| {
            l.split_whitespace()
                .map(|p| p.trim_end_matches("/tcp").parse::<u64>().unwrap())
        })
        .collect();
    assert_eq!(exposed, vec![port], "Dockerfile EXPOSE");
    assert!(
        docker.contains(&format!("LUMBERJACK_LISTEN=0.0.0.0:{port}")),
        "Dockerfile ENV LUMBERJACK_LISTEN"
    );
    assert!(
        docker.contains(&format!("http://127.0.0.1:{port}/healthz")),
        "Dockerfile HEALTHCHECK"
    );

    let listen = env_of(c)
        .into_iter()
        .find(|(k, _)| k == "LUMBERJACK_LISTEN")
        .expect("LUMBERJACK_LISTEN")
        .1;
    let addr: std::net::SocketAddr = listen.parse().unwrap();
    assert_eq!(u64::from(addr.port()), port);
    assert!(
        addr.ip().is_unspecified(),
        "a pod must listen on every interface, not {addr}"
    );

    let svc = manifest("service");
    let sp = &svc["spec"]["ports"][0];
    assert!(sp["targetPort"] == "http" || sp["targetPort"].as_u64() == Some(port));
    let selector = &svc["spec"]["selector"];
    let labels = &d["spec"]["template"]["metadata"]["labels"];
    for (k, v) in selector.as_object().unwrap() {
        assert_eq!(&labels[k], v, "the Service selects the pods");
    }
    let ing = manifest("ingress");
    let backend = &ing["spec"]["rules"][0]["http"]["paths"][0]["backend"]["service"];
    assert_eq!(backend["name"], svc["metadata"]["name"]);
    assert_eq!(backend["port"]["name"], sp["name"]);
}

#[derive(Debug, Parser)]
struct Cli {
    #[command(flatten)]
    args: ServeArgs,
}

#[test]
fn the_deployments_environment_is_a_valid_configuration() {
    let d = manifest("deployment");
    let mut argv = vec!["serve".to_string()];
    for (k, v) in env_of(container(&d)) {
        if let Some(flag) = k.strip_prefix("LUMBERJACK_") {
            argv.push(format!("--{}={v}", flag.to_lowercase().replace('_', "-")));
        }
    }
    for (k, v) in env_from_resources(container(&d)) {
        let flag = k.strip_prefix("LUMBERJACK_").expect("a service variable");
        argv.push(format!("--{}={v}", flag.to_lowercase().replace('_', "-")));
    }
    let cli = Cli::try_parse_from(&argv).unwrap_or_else(|e| panic!("{argv:?}: {e}"));
    let cfg = Config::try_from(cli.args).unwrap_or_else(|e| panic!("{argv:?}: {e}"));
    assert_eq!(cfg.listen.port(), 8080);
}

/// The pods listen on 0.0.0.0, so they must have tokens (issue 22): from a Secret, one of
/// each scope, and the service refuses the same environment without them.
#[test]
fn the_pods_get_their_tokens_from_a_secret() {
    let d = manifest("deployment");
    let c = container(&d);
    let tokens = c["env"]
        .as_array()
        .expect("env")
        .iter()
        .find(|v| v["name"] == "LUMBERJACK_AUTH_TOKENS")
        .expect("the pods are given tokens");
    assert_eq!(
        tokens["valueFrom"]["secretKeyRef"]["name"], "lumberjack-auth-tokens",
        "from the Secret, not a literal"
    );
    let text = secret_value("lumberjack-auth-tokens", "tokens");
    let parsed = lumberjack::service::auth::Tokens::parse(&text).expect("valid tokens");
    assert_eq!(parsed.len(), 3, "admin, write and read");
    let mut argv = vec!["serve".to_string(), "--listen=0.0.0.0:8080".to_string()];
    let without = Cli::try_parse_from(&argv).expect("flags");
    assert!(
        Config::try_from(without.args).is_err(),
        "0.0.0.0 without tokens is refused"
    );
    argv.push(format!("--auth-tokens={text}"));
    let with = Cli::try_parse_from(&argv).expect("flags");
    Config::try_from(with.args).expect("0.0.0.0 with the Secret's tokens");
}

/// The variables the downward API fills from the container's resources, with the values
/// Kubernetes would give them (`resourceFieldRef` with divisor 1: a plain number).
fn env_from_resources(c: &Value) -> Vec<(String, String)> {
    let env = c["env"].as_array().expect("env");
    env.iter()
        .filter_map(|v| {
            let field = &v["valueFrom"]["resourceFieldRef"];
            let resource = field["resource"].as_str()?;
            assert_eq!(field["containerName"], c["name"], "its own container");
            assert!(
                field["divisor"].is_null() || field["divisor"] == "1",
                "a divisor would change the unit"
            );
            let (kind, name) = resource.split_once('.').expect("limits.x or requests.x");
            let quantity = c["resources"][kind][name]
                .as_str()
                .expect("the resource is set");
            let bytes = lumberjack::service::memory::parse_bytes(quantity).expect("a quantity");
            Some((v["name"].as_str().unwrap().to_string(), bytes.to_string()))
        })
        .collect()
}

/// The service's memory budget is the pod's limit, through the downward API, and it holds
/// the reserves of as many solves as the deployment admits at once.
#[test]
fn the_memory_budget_is_the_pods_limit() {
    use lumberjack::service::memory::{account_bytes, parse_bytes, SOLVE_RESERVE_BYTES};
    let d = manifest("deployment");
    let c = container(&d);
    let from_pod = env_from_resources(c);
    let limit = from_pod
        .iter()
        .find(|(k, _)| k == "LUMBERJACK_MEMORY_LIMIT")
        .map(|(_, v)| v.parse::<u64>().unwrap())
        .expect("LUMBERJACK_MEMORY_LIMIT from the pod's resources");
    let pod_limit = parse_bytes(c["resources"]["limits"]["memory"].as_str().unwrap()).unwrap();
    assert_eq!(limit, pod_limit);
    assert_eq!(
        c["env"]
            .as_array()
            .unwrap()
            .iter()
            .find(|v| v["name"] == "LUMBERJACK_MEMORY_LIMIT")
            .unwrap()["valueFrom"]["resourceFieldRef"]["resource"],
        "limits.memory"
    );
    let solves: usize = env_of(c)
        .iter()
        .find(|(k, _)| k == "LUMBERJACK_MAX_CONCURRENT_SOLVES")
        .map_or(Config::default().max_concurrent_solves, |(_, v)| {
            v.parse().unwrap()
        });
    assert!(account_bytes(limit) > solves * SOLVE_RESERVE_BYTES);
}

#[test]
fn shutdown_and_proxies_outlast_the_longest_deadline() {
    let d = manifest("deployment");
    let max = deadline_max_s(&d);
    let grace = d["spec"]["template"]["spec"]["terminationGracePeriodSeconds"]
        .as_f64()
        .unwrap();
    // Draining waits for running solves (at most the longest deadline) plus a margin.
    assert!(
        grace > max + 2.0,
        "terminationGracePeriodSeconds {grace} vs deadline {max}"
    );
    let ing = manifest("ingress");
    let ann = &ing["metadata"]["annotations"];
    for key in ["proxy-read-timeout", "proxy-send-timeout"] {
        let v: f64 = ann[format!("nginx.ingress.kubernetes.io/{key}")]
            .as_str()
            .unwrap()
            .parse()
            .unwrap();
        // Longer than a stream, and than the gap between keep-alive comments.
        assert!(
            v > max && v > lumberjack::service::sse::KEEP_ALIVE.as_secs_f64(),
            "{key} {v}"
        );
    }
    assert_eq!(ann["nginx.ingress.kubernetes.io/proxy-buffering"], "off");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_probes_are_served() {
    let d = manifest("deployment");
    let c = container(&d);
    let app = spawn_app(test_config()).await;
    for (probe, want) in [("livenessProbe", "/healthz"), ("readinessProbe", "/readyz")] {
        let get = &c[probe]["httpGet"];
        let path = get["path"].as_str().unwrap();
        assert_eq!(path, want);
        assert_eq!(get["port"], "http", "{probe} uses the named port");
        let resp = app.client.get(app.url(path)).send().await.unwrap();
        assert_eq!(resp.status(), 200, "{probe} {path}");
    }
    // Readiness, unlike liveness, turns 503 while draining.
    app.shutdown.drain();
    assert_eq!(
        app.client
            .get(app.url("/readyz"))
            .send()
            .await
            .unwrap()
            .status(),
        503
    );
    assert_eq!(
        app.client
            .get(app.url("/healthz"))
            .send()
            .await
            .unwrap()
            .status(),
        200
    );
}
