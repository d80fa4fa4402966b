//! lumberjack: the shell around `lumberjack-core`. The HTTP service ([`service`]), the
//! offline commands ([`cli`]), the paper's experiments ([`bench`]), the ToulBar2 backend
//! ([`toulbar2`]) and the wire format they share ([`wire`]). The method itself lives in the
//! core crate, which does no I/O.

pub mod bench;
pub mod cli;
pub mod examples;
pub mod service;
pub mod toulbar2;
pub mod wire;
