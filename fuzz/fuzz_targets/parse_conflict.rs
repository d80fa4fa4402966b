//! libFuzzer target over the request edge: `wire::parse_conflict`, then `deadline_s` and
//! `to_conflict`. Any bytes; the properties are those of [`lumberjack_fuzz::check`]. Run with
//! `scripts/fuzz.sh` (cargo-fuzz; see docs/reliability.md).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    lumberjack_fuzz::check(data);
});
