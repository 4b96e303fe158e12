//! Where and when results were made: the build's git commit, the clock, the host, and the
//! manifest's record of an invocation.

use gpstps_core::manifest::Invocation;
use std::time::SystemTime;

/// The git commit this program was built from, if the build knew it.
pub fn git_commit() -> Option<String> {
    option_env!("GPSTPS_GIT_COMMIT").map(str::to_string)
}

/// Now, as RFC 3339 in UTC to the second.
pub fn now() -> String {
    humantime::format_rfc3339_seconds(SystemTime::now()).to_string()
}

/// The name of this host (from the kernel, else `$HOSTNAME`, else `unknown`).
pub fn hostname() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "unknown".into())
}

/// The manifest's record of this process, started now on `threads` worker threads and
/// still running.
pub fn invocation(threads: usize) -> Invocation {
    Invocation {
        command: std::env::args().collect(),
        started: now(),
        finished: None,
        threads,
        hostname: hostname(),
        outcome: "running".into(),
    }
}
