//! The fuzz target without libFuzzer: builds with a plain `cargo build` on any toolchain.
//!
//! `replay [--seconds S] [--seed N] [PATH...]` runs [`lumberjack_fuzz::check`] on every file
//! under each PATH (the corpus, crash files), then, for up to S seconds (default 10), on
//! seeded random mutations of those files (the same mutations as the integration test).
//! It stops at the first broken property with the input written to `replay-crash.bin`, and
//! exits 1; otherwise it prints what it ran and exits 0.
#![allow(clippy::print_stderr)]

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use lumberjack_fuzz::{check, mutate, Rng, Verdict};

fn files_under(path: &Path, out: &mut Vec<PathBuf>) -> std::io::Result<()> {
    if path.is_dir() {
        let mut entries: Vec<PathBuf> = std::fs::read_dir(path)?
            .map(|e| e.map(|e| e.path()))
            .collect::<Result<_, _>>()?;
        entries.sort();
        for e in entries {
            files_under(&e, out)?;
        }
    } else {
        out.push(path.to_path_buf());
    }
    Ok(())
}

fn run_one(data: &[u8], counts: &mut [u64; 4]) {
    let outcome = std::panic::catch_unwind(|| check(data));
    match outcome {
        Ok(v) => {
            counts[match v {
                Verdict::Accepted => 0,
                Verdict::Syntax => 1,
                Verdict::Shape => 2,
                Verdict::Semantic => 3,
            }] += 1;
        }
        Err(_) => {
            let _ = std::fs::write("replay-crash.bin", data);
            eprintln!("replay: a property broke; input written to replay-crash.bin");
            std::process::exit(1);
        }
    }
}

fn main() -> std::process::ExitCode {
    let mut seconds = 10.0_f64;
    let mut seed = 1_u64;
    let mut paths = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--seconds" => seconds = args.next().and_then(|v| v.parse().ok()).unwrap_or(seconds),
            "--seed" => seed = args.next().and_then(|v| v.parse().ok()).unwrap_or(seed),
            _ => paths.push(PathBuf::from(a)),
        }
    }
    let mut files = Vec::new();
    for p in &paths {
        if let Err(e) = files_under(p, &mut files) {
            eprintln!("replay: cannot read {}: {e}", p.display());
            return std::process::ExitCode::from(2);
        }
    }
    let inputs: Vec<Vec<u8>> = files.iter().filter_map(|f| std::fs::read(f).ok()).collect();
    let mut counts = [0u64; 4];
    for data in &inputs {
        run_one(data, &mut counts);
    }
    let replayed = counts.iter().sum::<u64>();
    let mut rng = Rng::new(seed);
    let until = Instant::now() + Duration::from_secs_f64(seconds.max(0.0));
    let mut mutated = 0u64;
    if !inputs.is_empty() {
        while Instant::now() < until {
            let base = &inputs[rng.below(inputs.len())];
            run_one(&mutate(base, &mut rng), &mut counts);
            mutated += 1;
        }
    }
    eprintln!(
        "replay: {replayed} corpus files, {mutated} mutations in {seconds} s: \
         {} accepted, {} syntax (400), {} shape (422), {} semantic (422); no property broken",
        counts[0], counts[1], counts[2], counts[3]
    );
    std::process::ExitCode::SUCCESS
}
