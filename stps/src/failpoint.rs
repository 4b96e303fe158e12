//! Pause points for crash tests, and failure points for tests of a full disk.
//!
//! With `GPSTPS_PAUSE_AT=<point>:<n>` in the environment, the n-th time the process
//! reaches `<point>` it prints `gpstps: paused at <point> <n>` on stderr and sleeps, so
//! that a test can SIGKILL it at exactly that moment (mid-iteration, between a temporary
//! file and its rename, during evaluation, while the results files are written). Without
//! the variable a point costs one relaxed atomic load.
//!
//! Points: `iteration` (after a batch is sampled, before the learner's update), `write`
//! (after a temporary file is written, before it is renamed into place), `evaluation`
//! (between the stochastic and the greedy evaluation), `results` (between two files of the
//! results folder).
//!
//! With `GPSTPS_FAIL_AT=<point>:<n>`, the n-th time the process reaches `<point>` and every
//! later time fail (as on a full disk); with `GPSTPS_FAIL_AT=<point>:<n>:<k>`, only k times
//! from the n-th. The first failure prints `gpstps: failing <point> <n>: <what>` on stderr.
//! Points: `write` (an atomic write, before its temporary file is written).

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::OnceLock;

struct Pause {
    point: String,
    at: u64,
    hits: AtomicU64,
}

fn pause() -> Option<&'static Pause> {
    static PAUSE: OnceLock<Option<Pause>> = OnceLock::new();
    PAUSE
        .get_or_init(|| {
            let spec = std::env::var("GPSTPS_PAUSE_AT").ok()?;
            let (point, at) = spec.rsplit_once(':')?;
            Some(Pause {
                point: point.to_string(),
                at: at.parse().ok()?,
                hits: AtomicU64::new(0),
            })
        })
        .as_ref()
}

/// Reach the pause point `point` (see the module docs).
pub fn hit(point: &str) {
    let Some(p) = pause() else {
        return;
    };
    if p.point != point {
        return;
    }
    let n = p.hits.fetch_add(1, Ordering::SeqCst) + 1;
    if n == p.at {
        eprintln!("gpstps: paused at {point} {n}");
        loop {
            std::thread::sleep(std::time::Duration::from_secs(3600));
        }
    }
}

struct Failure {
    point: String,
    from: u64,
    times: u64,
    hits: AtomicU64,
}

fn failure() -> Option<&'static Failure> {
    static FAILURE: OnceLock<Option<Failure>> = OnceLock::new();
    FAILURE
        .get_or_init(|| {
            let spec = std::env::var("GPSTPS_FAIL_AT").ok()?;
            let mut parts = spec.split(':');
            let point = parts.next()?.to_string();
            let from = parts.next()?.parse().ok()?;
            let times = match parts.next() {
                Some(k) => k.parse().ok()?,
                None => u64::MAX,
            };
            Some(Failure {
                point,
                from,
                times,
                hits: AtomicU64::new(0),
            })
        })
        .as_ref()
}

/// Whether this time at the failure point `point` fails (see the module docs); `what` is
/// what fails, for the message.
pub fn fails(point: &str, what: &dyn std::fmt::Display) -> bool {
    let Some(f) = failure() else {
        return false;
    };
    if f.point != point {
        return false;
    }
    let n = f.hits.fetch_add(1, Ordering::SeqCst) + 1;
    let failing = n >= f.from && n - f.from < f.times;
    if failing && n == f.from {
        eprintln!("gpstps: failing {point} {n}: {what}");
    }
    failing
}
