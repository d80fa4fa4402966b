//! The pure core of lumberjack: the multi-manoeuvre Lumberjack method of Schmidt, Chaboud and
//! Pralet ("Tackling Air Traffic Conflicts as a Weighted CSP", `shared/paper`).
//!
//! The modules follow the paper's steps: [`model`] (the conflict), [`trajectory`] (Step 1),
//! [`separation`] (Step 2), [`search`] (Step 3), [`instance`] (one conflict at one
//! discretisation: Steps 1 to 3), [`anytime`] (Section 5), plus [`sector`] (a whole sector,
//! split into clusters solved by urgency), [`advisory`] (orders in ATC phrasing),
//! [`alternatives`] (the controller's choice: the best plans by other measures over a
//! rung), [`probe`] (a controller's trial orders flown, and the best completion),
//! [`best_effort`] (conflicts no separated set resolves), [`geometry`] and [`kinematics`]
//! (the plane and straight legs) and [`scenario`] (the benchmarks).
//!
//! **Invariant:** nothing here does I/O, spawns processes, reads the clock except through
//! [`search::Budget`], or knows about HTTP.

pub mod advisory;
pub mod alternatives;
pub mod anytime;
pub mod best_effort;
pub mod geometry;
pub mod instance;
pub mod kinematics;
pub mod model;
pub mod probe;
pub mod scenario;
pub mod search;
pub mod sector;
pub mod separation;
pub mod trajectory;
