//! The optional ToulBar2 backend: writes the `.wcsp` export to a temporary file, runs the
//! `toulbar2` binary under a wall-clock timeout (its `-timer` counts CPU time after loading,
//! so a huge instance could otherwise outlive any deadline), and reads its answer back with
//! the core's parser. Its exit code is 0 whatever happens, so only the output is trusted.

use std::io::Read;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use lumberjack_core::instance::{RunnerError, WcspRunner};
use lumberjack_core::search::wcsp::{parse_toulbar2_output, Toulbar2Answer};
use lumberjack_core::search::Budget;

/// Why ToulBar2 could not be run.
#[derive(Debug, thiserror::Error)]
pub enum Toulbar2Error {
    #[error("toulbar2 is not installed (apt-get install toulbar2)")]
    NotInstalled,
    #[error("toulbar2 i/o: {0}")]
    Io(#[from] std::io::Error),
    #[error("toulbar2 was killed after the {0:?} wall-clock timeout")]
    Timeout(Duration),
}

/// ToulBar2 as the core's [`WcspRunner`]: the wall-clock limit is the budget's deadline.
#[derive(Debug, Clone, Copy, Default)]
pub struct Toulbar2;

impl WcspRunner for Toulbar2 {
    fn run(
        &self,
        wcsp: &str,
        ub: Option<i64>,
        budget: &Budget,
    ) -> Result<Toulbar2Answer, RunnerError> {
        let timeout = budget.deadline().map_or(Duration::MAX, |d| {
            d.saturating_duration_since(Instant::now())
        });
        match solve(wcsp, ub, timeout) {
            Ok(answer) => Ok(answer),
            Err(Toulbar2Error::Timeout(_)) => Ok(Toulbar2Answer::TimeLimit),
            Err(Toulbar2Error::NotInstalled) => Err(RunnerError::NotInstalled),
            Err(Toulbar2Error::Io(e)) => Err(RunnerError::Io(e.to_string())),
        }
    }
}

/// The binary to run: `LUMBERJACK_TOULBAR2` or `toulbar2` on the `PATH`.
pub fn binary() -> Option<PathBuf> {
    let name = std::env::var_os("LUMBERJACK_TOULBAR2").unwrap_or_else(|| "toulbar2".into());
    let p = PathBuf::from(&name);
    if p.components().count() > 1 {
        return p.is_file().then_some(p);
    }
    std::env::var_os("PATH").and_then(|paths| {
        std::env::split_paths(&paths)
            .map(|d| d.join(&name))
            .find(|c| c.is_file())
    })
}

/// Runs ToulBar2 on a `.wcsp` text; `ub` is passed as `-ub=` (the paper gives greedy + 1).
pub fn solve(
    wcsp: &str,
    ub: Option<i64>,
    timeout: Duration,
) -> Result<Toulbar2Answer, Toulbar2Error> {
    let bin = binary().ok_or(Toulbar2Error::NotInstalled)?;
    let dir = std::env::temp_dir();
    let path = dir.join(format!(
        "lumberjack-{}-{}.wcsp",
        std::process::id(),
        uuid::Uuid::new_v4().simple()
    ));
    std::fs::write(&path, wcsp)?;
    let _cleanup = RemoveOnDrop(path.clone());
    let mut cmd = Command::new(bin);
    cmd.arg(&path).arg("-s");
    if let Some(ub) = ub {
        cmd.arg(format!("-ub={ub}"));
    }
    let mut child = cmd
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()?;
    let mut stdout = child
        .stdout
        .take()
        .ok_or_else(|| std::io::Error::other("no stdout"))?;
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = stdout.read_to_string(&mut s);
        s
    });
    let start = Instant::now();
    loop {
        if child.try_wait()?.is_some() {
            break;
        }
        if start.elapsed() >= timeout {
            let _ = child.kill();
            let _ = child.wait();
            return Err(Toulbar2Error::Timeout(timeout));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let out = reader.join().unwrap_or_default();
    Ok(parse_toulbar2_output(&out))
}

struct RemoveOnDrop(PathBuf);

impl Drop for RemoveOnDrop {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}
