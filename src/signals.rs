//! Ctrl-C and SIGTERM: a request to stop at the next checkpoint.
//!
//! The `stps` program installs its own handler. A host that owns the process's signals (the
//! Python package: Python's own SIGINT handler raises `KeyboardInterrupt`) calls
//! [`leave_signals_to_host`] first and asks for the stop itself with [`request_stop`].

use crate::exit_codes::EXIT_INTERRUPTED;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

/// Whether a host handles the signals, so that no handler is installed here.
static HOST_HANDLES_SIGNALS: AtomicBool = AtomicBool::new(false);

/// The one stop flag of the process.
fn flag() -> &'static Arc<AtomicBool> {
    static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    FLAG.get_or_init(|| Arc::new(AtomicBool::new(false)))
}

/// The flag that Ctrl-C (SIGINT) or SIGTERM (a cluster preempting the job) sets: runs
/// stop at their next checkpoint. A second signal ends the process at once (what was
/// checkpointed is kept). Unless [`leave_signals_to_host`] was called, the first call
/// installs the handler.
pub fn interrupt_flag() -> Arc<AtomicBool> {
    static HANDLER: OnceLock<()> = OnceLock::new();
    if !HOST_HANDLES_SIGNALS.load(Ordering::SeqCst) {
        HANDLER.get_or_init(|| {
            let seen = flag().clone();
            // Without a handler (another one is installed) Ctrl-C just ends the process,
            // which loses nothing that was checkpointed.
            let _ = ctrlc::set_handler(move || {
                if seen.swap(true, Ordering::SeqCst) {
                    std::process::exit(i32::from(EXIT_INTERRUPTED));
                }
                eprintln!("\nstopping at the next checkpoint (Ctrl-C again to stop now)");
            });
        });
    }
    flag().clone()
}

/// Install no signal handler: the host process keeps its own and calls [`request_stop`].
pub fn leave_signals_to_host() {
    HOST_HANDLES_SIGNALS.store(true, Ordering::SeqCst);
}

/// Ask the runs under way to stop at their next checkpoint, as a first Ctrl-C does.
pub fn request_stop() {
    flag().store(true, Ordering::SeqCst);
}

/// Withdraw a stop request, before a host starts another command in the same process.
pub fn clear_stop_request() {
    flag().store(false, Ordering::SeqCst);
}
