//! The example conflicts shipped in `examples/`, embedded in the binary so that the service
//! and the display can offer them with no files around.

/// An embedded example: its name (the file stem), a title, and the request document.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Example {
    pub name: &'static str,
    pub title: &'static str,
    pub json: &'static str,
}

pub const EXAMPLES: &[Example] = &[
    Example {
        name: "crossing",
        title: "Two aircraft crossing at right angles",
        json: include_str!("../examples/crossing.json"),
    },
    Example {
        name: "head-on",
        title: "Two aircraft head-on on the same track",
        json: include_str!("../examples/head-on.json"),
    },
    Example {
        name: "roundabout",
        title: "Four aircraft through a common centre",
        json: include_str!("../examples/roundabout.json"),
    },
    Example {
        name: "overtake",
        title: "A fast aircraft catching a slower one on the same track",
        json: include_str!("../examples/overtake.json"),
    },
    Example {
        name: "crossing-geo",
        title: "Two aircraft crossing, positions in WGS84 (south of Paris)",
        json: include_str!("../examples/crossing-geo.json"),
    },
    Example {
        name: "wind-climb-locked",
        title: "Layered wind, routes, a climb through the others' level, a locked aircraft",
        json: include_str!("../examples/wind-climb-locked.json"),
    },
    Example {
        name: "swiss-fl380",
        title: "Real ADS-B (Switzerland, 2018-08-01): DLH62Y and TRA421U head-on at FL380",
        json: include_str!("../examples/swiss-fl380.json"),
    },
];

pub fn find(name: &str) -> Option<&'static Example> {
    EXAMPLES.iter().find(|e| e.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::parse_conflict;
    use lumberjack_core::model::Limits;

    #[test]
    fn every_example_is_a_valid_conflict() {
        for e in EXAMPLES {
            let req =
                parse_conflict(e.json.as_bytes()).unwrap_or_else(|err| panic!("{}: {err}", e.name));
            req.to_conflict(&Limits::default())
                .unwrap_or_else(|err| panic!("{}: {err}", e.name));
        }
    }
}
