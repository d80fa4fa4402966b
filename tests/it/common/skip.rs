//! The skip rule for tests that need an installed tool (toulbar2, redis-server): a local run
//! without it skips with a message; under CI (`CI=true` or `CI=1`) its absence fails, since
//! `.ci/run` installs it and a skip there would pass without testing anything.

/// True when the environment says CI.
pub fn in_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| v.eq_ignore_ascii_case("true") || v == "1")
}

/// True when `present`; otherwise false with a message naming `what` and how to install it.
///
/// # Panics
/// When it is missing under CI.
pub fn require(present: bool, what: &str, install: &str) -> bool {
    if present {
        return true;
    }
    assert!(!in_ci(), "{what} is missing and CI is set: {install}");
    eprintln!("SKIPPED: {what} is missing ({install})");
    false
}

/// True when toulbar2 can be run (`LUMBERJACK_TOULBAR2`, else the PATH); the rule above.
pub fn toulbar2_installed() -> bool {
    let looked_for =
        std::env::var("LUMBERJACK_TOULBAR2").unwrap_or_else(|_| "toulbar2 on the PATH".into());
    require(
        lumberjack::toulbar2::binary().is_some(),
        &format!("toulbar2 ({looked_for})"),
        "scripts/install-deps.sh installs it",
    )
}
