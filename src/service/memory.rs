//! How much memory the process may use, and how much it uses: the shell's half of the memory
//! budget (the core's half is `search::budget::MemoryAccount`, which only holds a number).
//!
//! - **The limit** is `--memory-limit` when given; otherwise the cgroup's limit (v2
//!   `memory.max`, v1 `memory.limit_in_bytes`), which is the pod's limit under Kubernetes;
//!   otherwise [`RAM_FRACTION`] of the machine's RAM (`/proc/meminfo`).
//! - **The solves' account** is the limit less [`process_reserve_bytes`]: what the process
//!   holds that no solve charges (the runtime, the event logs, thread stacks, the
//!   allocator's own slack). Each admitted solve also takes [`SOLVE_RESERVE_BYTES`] for its
//!   lifetime, for what it holds outside its rungs; admission refuses when that is not left.
//! - **Resident memory** (`VmRSS`, `VmHWM` of `/proc/self/status`) for `/metrics`.
//!
//! Parsing is kept apart from reading, so that every format is tested on strings. This module
//! reads files and decides nothing about a solve.

use std::path::Path;

/// The share of the machine's RAM taken by default when no cgroup limits the process: the
/// rest is for the other processes of a machine the service does not own.
pub const RAM_FRACTION: f64 = 0.5;

/// The smallest `--memory-limit`: below it not even one solve of a few aircraft fits.
pub const MIN_MEMORY_LIMIT_BYTES: u64 = 64 << 20;

/// What an admitted solve holds besides its rungs (its request, conflict, event log, the
/// stacks of its threads), charged to the account from admission until its thread returns.
pub const SOLVE_RESERVE_BYTES: usize = 16 << 20;

/// Where the limit came from, for the start-up log line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LimitSource {
    Flag,
    CgroupV2,
    CgroupV1,
    /// [`RAM_FRACTION`] of `/proc/meminfo`'s `MemTotal`.
    Ram,
    /// Nothing could be read: a conservative 1 GiB.
    Fallback,
}

impl LimitSource {
    pub fn as_str(self) -> &'static str {
        match self {
            LimitSource::Flag => "flag",
            LimitSource::CgroupV2 => "cgroup-v2",
            LimitSource::CgroupV1 => "cgroup-v1",
            LimitSource::Ram => "ram",
            LimitSource::Fallback => "fallback",
        }
    }
}

/// The process's memory limit and where it came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MemoryLimit {
    pub bytes: u64,
    pub source: LimitSource,
}

const FALLBACK_LIMIT_BYTES: u64 = 1 << 30;

/// The limit of this process when no flag gives one: the cgroup's, else a fraction of RAM.
pub fn detect_limit() -> MemoryLimit {
    let read = |p: &str| std::fs::read_to_string(Path::new(p)).ok();
    let ram = read("/proc/meminfo").and_then(|t| mem_total_bytes(&t));
    detect_from(
        read("/sys/fs/cgroup/memory.max").as_deref(),
        read("/sys/fs/cgroup/memory/memory.limit_in_bytes").as_deref(),
        ram,
    )
}

/// [`detect_limit`] on the files' contents. A cgroup "limit" at or above the machine's RAM
/// (v1 writes a huge number when there is none) is no limit.
fn detect_from(v2: Option<&str>, v1: Option<&str>, ram_bytes: Option<u64>) -> MemoryLimit {
    let below_ram = |b: u64| ram_bytes.is_none_or(|ram| b < ram);
    if let Some(bytes) = v2.and_then(cgroup_bytes).filter(|&b| below_ram(b)) {
        return MemoryLimit {
            bytes,
            source: LimitSource::CgroupV2,
        };
    }
    if let Some(bytes) = v1.and_then(cgroup_bytes).filter(|&b| below_ram(b)) {
        return MemoryLimit {
            bytes,
            source: LimitSource::CgroupV1,
        };
    }
    match ram_bytes {
        Some(ram) => MemoryLimit {
            bytes: (ram as f64 * RAM_FRACTION) as u64,
            source: LimitSource::Ram,
        },
        None => MemoryLimit {
            bytes: FALLBACK_LIMIT_BYTES,
            source: LimitSource::Fallback,
        },
    }
}

/// A cgroup limit file: a number of bytes, or `max` for none.
fn cgroup_bytes(text: &str) -> Option<u64> {
    text.trim().parse().ok()
}

/// `MemTotal:  24684264 kB` of `/proc/meminfo`, in bytes.
fn mem_total_bytes(meminfo: &str) -> Option<u64> {
    status_kb(meminfo, "MemTotal:").map(|kb| kb * 1024)
}

/// The `kB` value of the line starting with `key` in a `/proc` table.
fn status_kb(text: &str, key: &str) -> Option<u64> {
    let line = text.lines().find(|l| l.starts_with(key))?;
    let mut words = line[key.len()..].split_whitespace();
    let kb = words.next()?.parse().ok()?;
    (words.next() == Some("kB")).then_some(kb)
}

/// Resident memory of this process now (`VmRSS`), bytes.
pub fn resident_bytes() -> Option<u64> {
    self_status_kb("VmRSS:")
}

/// The most resident memory this process has had (`VmHWM`), bytes.
pub fn peak_resident_bytes() -> Option<u64> {
    self_status_kb("VmHWM:")
}

fn self_status_kb(key: &str) -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    status_kb(&status, key).map(|kb| kb * 1024)
}

/// What the process holds that no solve charges to the account (the runtime, event logs,
/// the allocator's cache): an eighth of the limit, at least 32 MiB. Measured
/// (docs/benchmarks.md, "Memory"): the idle server holds about 7 MiB, and four concurrent
/// 24-aircraft solves under 2 GiB peaked at 1.61 to 1.65 GiB resident with 1.745 GiB
/// charged; with jemalloc's default 10 s decay the allocator's cache took one run to 1.85 GiB.
pub fn process_reserve_bytes(limit_bytes: u64) -> u64 {
    (limit_bytes / 8).max(32 << 20)
}

/// The bytes all solves may charge together under `limit_bytes`.
pub fn account_bytes(limit_bytes: u64) -> usize {
    let bytes = limit_bytes.saturating_sub(process_reserve_bytes(limit_bytes));
    usize::try_from(bytes).unwrap_or(usize::MAX)
}

/// A byte count as written in a flag: `2147483648`, `2GiB`, `2Gi`, `512MiB`, `1.5G`
/// (`k`, `M`, `G`, `T` are powers of 1000 as in Kubernetes quantities, `Ki`, `Mi`, `Gi`, `Ti`
/// powers of 1024; a trailing `B` is allowed).
pub fn parse_bytes(text: &str) -> Option<u64> {
    let t = text.trim();
    let t = t.strip_suffix('B').unwrap_or(t);
    let split = t
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(t.len());
    let (number, unit) = t.split_at(split);
    let scale: f64 = match unit {
        "" => 1.0,
        "k" | "K" => 1e3,
        "M" => 1e6,
        "G" => 1e9,
        "T" => 1e12,
        "Ki" => 1024.0,
        "Mi" => 1024.0 * 1024.0,
        "Gi" => 1024.0 * 1024.0 * 1024.0,
        "Ti" => 1024.0 * 1024.0 * 1024.0 * 1024.0,
        _ => return None,
    };
    if unit.is_empty() && !number.contains('.') {
        return number.parse().ok();
    }
    let value: f64 = number.parse().ok()?;
    let bytes = value * scale;
    (bytes.is_finite() && bytes >= 0.0 && bytes < u64::MAX as f64).then_some(bytes as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    const GIB: u64 = 1 << 30;

    #[test]
    fn quantities_parse_as_kubernetes_writes_them() {
        assert_eq!(parse_bytes("2147483648"), Some(2 * GIB));
        assert_eq!(parse_bytes("2Gi"), Some(2 * GIB));
        assert_eq!(parse_bytes("2GiB"), Some(2 * GIB));
        assert_eq!(parse_bytes(" 512Mi "), Some(512 << 20));
        assert_eq!(parse_bytes("1.5G"), Some(1_500_000_000));
        assert_eq!(parse_bytes("4k"), Some(4000));
        for bad in ["", "Gi", "2 GiB", "-1", "2XB", "1e9", "1..2G"] {
            assert_eq!(parse_bytes(bad), None, "{bad:?}");
        }
    }

    #[test]
    fn the_cgroup_limit_wins_and_none_is_no_limit() {
        let ram = Some(24 * GIB);
        let v2 = detect_from(Some("4294967296\n"), None, ram);
        assert_eq!((v2.bytes, v2.source), (4 * GIB, LimitSource::CgroupV2));
        let v1 = detect_from(Some("max\n"), Some("2147483648\n"), ram);
        assert_eq!((v1.bytes, v1.source), (2 * GIB, LimitSource::CgroupV1));
        // v1 without a limit says 2^63 rounded to a page.
        let none = detect_from(None, Some("9223372036854771712\n"), ram);
        assert_eq!((none.bytes, none.source), (12 * GIB, LimitSource::Ram));
        let nothing = detect_from(None, None, None);
        assert_eq!(nothing.source, LimitSource::Fallback);
    }

    #[test]
    fn proc_tables_are_read_in_kb() {
        let meminfo = "MemTotal:       24684264 kB\nMemFree:        13735772 kB\n";
        assert_eq!(mem_total_bytes(meminfo), Some(24_684_264 * 1024));
        let status = "Name:\tlumberjack\nVmHWM:\t  2228888 kB\nVmRSS:\t    5260 kB\n";
        assert_eq!(status_kb(status, "VmRSS:"), Some(5260));
        assert_eq!(status_kb(status, "VmHWM:"), Some(2_228_888));
        assert_eq!(status_kb("VmRSS: 12 MB", "VmRSS:"), None);
        assert!(resident_bytes().is_some_and(|b| b > 0));
        // One snapshot: two reads of the live file race with the process's own growth.
        let live = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
        let (rss_kb, hwm_kb) = (status_kb(&live, "VmRSS:"), status_kb(&live, "VmHWM:"));
        assert!(rss_kb.is_some_and(|kb| kb > 0) && hwm_kb >= rss_kb);
    }

    #[test]
    fn the_account_leaves_the_reserve() {
        assert_eq!(account_bytes(2 * GIB), (2 * GIB - GIB / 4) as usize);
        assert_eq!(account_bytes(64 << 20), 32 << 20);
        assert_eq!(account_bytes(0), 0);
    }
}
