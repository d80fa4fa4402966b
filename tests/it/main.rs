//! The integration tests: one crate, so that the suite links once against the service (issue
//! 25). One module per area; `common` holds what they share (the in-process server, the
//! spawned binary, the SSE reader, `wait_for`, the skip rule and the timing slack).
//!
//! Two tiers, by name (`.config/nextest.toml`): a test whose name starts with `slow_` needs a long
//! real-time stream, load or several processes under load, and runs in the slow tier
//! (`scripts/test-slow.sh`, and `.ci/run`); every other test is in the fast tier
//! (`scripts/test.sh`, the README's test command).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::print_stderr)]

mod common;
/// The fuzz target's own classifier of request bodies, shared with `reliability`.
#[path = "../../fuzz/src/lib.rs"]
mod fuzz_check;

mod api;
mod choice;
mod cli;
mod dense;
mod deploy_manifests;
mod load;
mod memory;
mod module_graph;
mod openapi_contract;
mod reliability;
mod replicas;
mod sector;
mod solver_choice;
mod stability;
mod supersede;
mod time;
mod toulbar2;
mod traffic;
mod vertical;
