//! The release binary as a real process: spawned on 127.0.0.1 port 0, its address read from
//! the `listening on http://ADDR` line it prints first, killed when dropped.

use std::io::{BufRead, BufReader};
use std::process::{Child, ChildStdout, Command, Stdio};

/// The binary cargo built for these tests (same profile).
pub fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_lumberjack")
}

/// A `lumberjack serve` process and its address; killed (if still running) when dropped.
pub struct Served {
    pub child: Child,
    /// `http://127.0.0.1:PORT`
    pub base: String,
    /// The rest of its standard output, kept open so that the server never writes to a closed
    /// pipe.
    pub _stdout: BufReader<ChildStdout>,
}

impl Served {
    pub fn url(&self, path: &str) -> String {
        format!("{}{path}", self.base)
    }

    pub fn pid(&self) -> u32 {
        self.child.id()
    }
}

impl Drop for Served {
    fn drop(&mut self) {
        if matches!(self.child.try_wait(), Ok(None)) {
            let _ = self.child.kill();
        }
        let _ = self.child.wait();
    }
}

/// Spawns `command` (a `serve` with `--listen 127.0.0.1:0`; its stdout is taken here) and
/// waits for the line that says where it listens.
pub fn serve(command: &mut Command) -> Served {
    let mut child = command
        .stdout(Stdio::piped())
        .spawn()
        .expect("the server starts");
    let mut stdout = BufReader::new(child.stdout.take().expect("stdout is piped"));
    let mut line = String::new();
    stdout
        .read_line(&mut line)
        .expect("reads the server's first line");
    let base = line
        .trim()
        .strip_prefix("listening on ")
        .filter(|b| b.starts_with("http://"))
        .unwrap_or_else(|| panic!("unexpected first line {line:?}"))
        .to_string();
    Served {
        child,
        base,
        _stdout: stdout,
    }
}

/// Sends `signal` (e.g. `-TERM`) to a process with `kill`.
pub fn send_signal(pid: u32, signal: &str) {
    let status = Command::new("kill")
        .args([signal, &pid.to_string()])
        .status()
        .expect("kill runs");
    assert!(status.success(), "kill {signal} {pid}");
}
