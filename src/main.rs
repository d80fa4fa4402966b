//! The `lumberjack` binary: parses the command line and hands over to [`lumberjack::cli`].
//!
//! Its allocator is jemalloc, with background threads and a 1 s decay (`Cargo.toml`,
//! `.cargo/config.toml`): solve threads come and go and each rung frees hundreds of MiB at
//! once, which glibc's malloc keeps in its arenas (measured in docs/benchmarks.md, "Memory").
//! Memory the process keeps but no solve holds is invisible to
//! the memory budget, so an allocator that gives it back is what lets the budget keep the
//! process under its limit.

#[cfg(not(target_env = "msvc"))]
#[global_allocator]
static GLOBAL: tikv_jemallocator::Jemalloc = tikv_jemallocator::Jemalloc;

fn main() -> std::process::ExitCode {
    lumberjack::cli::main()
}
