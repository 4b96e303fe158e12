//! The exit codes of `stps` besides success (0) and failure (1).

/// Exit code of a run stopped by Ctrl-C or SIGTERM (128 + SIGINT): its runs are
/// checkpointed and resume.
pub const EXIT_INTERRUPTED: u8 = 130;
