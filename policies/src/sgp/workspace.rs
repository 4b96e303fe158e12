//! Buffers kept between evaluations of the bound.

use super::blocked;

/// Reusable buffers (`K_mn` and per-chunk blocks), so that repeated bound evaluations
/// (inside L-BFGS) do not allocate the large arrays each time. Resized automatically when the
/// shapes change.
#[derive(Debug, Clone, Default)]
pub struct Workspace {
    pub(super) bufs: blocked::Buffers,
}

impl Workspace {
    /// An empty workspace.
    pub fn new() -> Self {
        Self::default()
    }
}
