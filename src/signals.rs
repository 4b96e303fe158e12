//! Ctrl-C and SIGTERM: a request to stop at the next checkpoint.

use crate::exit_codes::EXIT_INTERRUPTED;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

/// The flag that Ctrl-C (SIGINT) or SIGTERM (a cluster preempting the job) sets: runs
/// stop at their next checkpoint. A second signal ends the process at once (what was
/// checkpointed is kept).
pub fn interrupt_flag() -> Arc<AtomicBool> {
    static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        let seen = flag.clone();
        // Without a handler (another one is installed) Ctrl-C just ends the process,
        // which loses nothing that was checkpointed.
        let _ = ctrlc::set_handler(move || {
            if seen.swap(true, Ordering::SeqCst) {
                std::process::exit(i32::from(EXIT_INTERRUPTED));
            }
            eprintln!("\nstopping at the next checkpoint (Ctrl-C again to stop now)");
        });
        flag
    })
    .clone()
}
