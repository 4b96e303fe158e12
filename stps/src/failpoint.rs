//! Pause points for crash tests.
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
