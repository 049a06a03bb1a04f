//! Every thread's stack of a node that stopped answering, for a failure to carry its own
//! evidence: a bring-up that timed out has been seen, rarely and only under the test harness,
//! with a node whose whole runtime was blocked (it logged nothing after "node up", not even its
//! SIGINT). Only when `AGREE_STACKS_ON_HANG=1` (the system tests set it) and gdb is on PATH: a
//! user's failed launch stays as quick and as short as before.

use std::process::Command;
use std::time::Duration;

/// The variable that asks for the stacks.
pub const ENV: &str = "AGREE_STACKS_ON_HANG";

/// [`stacks`] of `pid` when asked for (`AGREE_STACKS_ON_HANG=1`), else `None`.
pub fn of(pid: u32) -> Option<String> {
    (std::env::var(ENV).as_deref() == Ok("1")).then(|| stacks(pid))
}

/// gdb's `thread apply all bt` of `pid`, or why there is none.
pub fn stacks(pid: u32) -> String {
    // Bounded: gdb reading a debug build's symbols takes seconds, and must not hold the launch.
    let out = Command::new("timeout")
        .arg(Duration::from_secs(60).as_secs().to_string())
        .args(["gdb", "-batch", "-nx", "-p", &pid.to_string()])
        .args(["-ex", "thread apply all bt 30"])
        .output();
    match out {
        Ok(o) if o.status.success() => String::from_utf8_lossy(&o.stdout)
            .lines()
            // The threads and their frames; not gdb's chatter about symbols.
            .filter(|l| l.starts_with("Thread ") || l.starts_with('#'))
            .collect::<Vec<_>>()
            .join("\n"),
        Ok(o) => format!(
            "gdb gave no stacks ({}): {}",
            o.status,
            String::from_utf8_lossy(&o.stderr).trim()
        ),
        Err(e) => format!("no gdb: {e}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_waiting_process_shows_its_threads() {
        if Command::new("gdb").arg("--version").output().is_err() {
            eprintln!("a_waiting_process_shows_its_threads: skipped, no gdb on PATH");
            return;
        }
        let mut child = Command::new("sleep").arg("30").spawn().expect("sleep");
        let s = stacks(child.id());
        let _ = child.kill();
        let _ = child.wait();
        assert!(s.starts_with("Thread 1 ") && s.contains("\n#0 "), "{s}");
    }
}
