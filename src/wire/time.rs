//! Instants on the wire: [`WireTime`], read as RFC 3339 with any offset and written as UTC to
//! the millisecond. The core counts seconds from the picture's `state_time` and reads no clock;
//! instants are added at this edge. Depends on nothing else of the wire.

use std::time::SystemTime;

use ::time::format_description::well_known::Rfc3339;
use serde::{Deserialize, Serialize};

use ::time::OffsetDateTime;

/// An instant on the wire (`state_time`, an order's `at`, an advisory's `emitted_at`): read
/// as RFC 3339 with any offset, written as RFC 3339 UTC to the millisecond, truncated
/// (`2026-12-15T11:46:48.123Z`), so that a written instant is never later than the true one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Deserialize, Serialize)]
#[serde(try_from = "String", into = "String")]
pub struct WireTime(OffsetDateTime);

impl WireTime {
    pub fn from_system(t: SystemTime) -> Self {
        Self(OffsetDateTime::from(t))
    }

    pub fn now() -> Self {
        Self::from_system(SystemTime::now())
    }

    pub fn to_system(self) -> SystemTime {
        SystemTime::from(self.0)
    }

    /// `s` seconds later (earlier when negative), saturating at the ends of the calendar.
    pub fn plus_s(self, s: f64) -> Self {
        Self(
            self.0
                .saturating_add(::time::Duration::saturating_seconds_f64(s)),
        )
    }

    /// Seconds from `earlier` to `self` (negative when `earlier` is later).
    pub fn seconds_since(self, earlier: WireTime) -> f64 {
        (self.0 - earlier.0).as_seconds_f64()
    }

    /// Parses RFC 3339 (`2026-12-15T11:46:48Z`, `...48.250+01:00`).
    pub fn parse(text: &str) -> Result<Self, String> {
        OffsetDateTime::parse(text, &Rfc3339)
            .map(|t| Self(t.to_offset(::time::UtcOffset::UTC)))
            .map_err(|e| format!("{text:?} is not an RFC 3339 date-time ({e})"))
    }
}

impl TryFrom<String> for WireTime {
    type Error = String;
    fn try_from(s: String) -> Result<Self, String> {
        Self::parse(&s)
    }
}

impl std::fmt::Display for WireTime {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let t = self.0;
        write!(
            f,
            "{:04}-{:02}-{:02}T{:02}:{:02}:{:02}.{:03}Z",
            t.year(),
            u8::from(t.month()),
            t.day(),
            t.hour(),
            t.minute(),
            t.second(),
            t.millisecond()
        )
    }
}

impl From<WireTime> for String {
    fn from(t: WireTime) -> String {
        t.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wire_times_read_rfc_3339_and_write_utc_milliseconds() {
        let t = WireTime::parse("2026-12-15T12:30:00.250+01:00").expect("an offset");
        assert_eq!(t.to_string(), "2026-12-15T11:30:00.250Z");
        assert_eq!(WireTime::parse("2026-12-15T11:30:00.25Z"), Ok(t));
        // Truncated, never rounded up: a written instant is never later than the true one.
        assert_eq!(t.plus_s(0.0009).to_string(), "2026-12-15T11:30:00.250Z");
        assert_eq!(t.plus_s(31.5).seconds_since(t), 31.5);
        for bad in ["2026-12-15T11:30:00", "2026-12-15", "yesterday", ""] {
            assert!(WireTime::parse(bad).is_err(), "{bad}");
        }
        let json = serde_json::to_string(&t).expect("serialises");
        assert_eq!(json, "\"2026-12-15T11:30:00.250Z\"");
    }
}
