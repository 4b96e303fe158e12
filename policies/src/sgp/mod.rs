//! Weighted sparse GP regression: the collapsed (Titsias 2009) variational bound with per-point
//! weights, its analytic gradient and the optimal posterior `q(u)`.
//!
//! # The objective (docs/method.md, "The weighted sparse-GP bound")
//!
//! With data `X` (`N x D`), targets `y`, weights `w > 0`, pseudo-inputs `Z` (`M x D`), kernel
//! `k`, noise variance `sigma^2`, constant prior mean `m`, `W = diag(w)` and
//! `Q_nn = K_nm K_mm^-1 K_mn` (`K_mm` with `jitter` on its diagonal, `k_ii` without):
//!
//! ```text
//! F = log N(y | m 1, Q_nn + sigma^2 W^-1) - 1/(2 sigma^2) sum_i w_i (k_ii - q_ii) + 1/2 sum_i log w_i
//! ```
//!
//! Every constant is kept, so for `w = 1` this is GPflow's SGPR ELBO. It is computed in
//! `O(N M^2)` time and `O(N M)` memory through `L = chol(K_mm + jitter I)`,
//! `A = L^-1 K_mn diag(sqrt(p))` with `p_i = w_i / sigma^2`, `B = I + A A^T`, `L_B = chol(B)`
//! and `c = L_B^-1 A (sqrt(p) . (y - m))`:
//!
//! ```text
//! F = -N/2 log 2pi + 1/2 sum log p_i - sum log diag(L_B) - 1/2 sum p_i r_i^2 + 1/2 |c|^2
//!     - 1/2 sum p_i k_ii + 1/2 tr(A A^T) + 1/2 sum log w_i,          r = y - m.
//! ```
//!
//! # Gradient
//!
//! With `P = diag(p)`, `U = K_mn`, `K = K_mm + jitter I`, `Phi = K + U P U^T = L B L^T` and
//! `beta = Phi^-1 U P r`:
//!
//! ```text
//! dF/dK      = 1/2 K^-1 - 1/2 (Phi^-1 + beta beta^T) - 1/2 K^-1 U P U^T K^-1
//! dF/dU      = beta (P r)^T + (K^-1 - Phi^-1 - beta beta^T) U P
//! dF/dk_ii   = -p_i / 2
//! dF/dm      = sum_i p_i (r_i - (U^T beta)_i)
//! dF/dsigma2 = -1/(2 sigma^2) [N - (M - tr B^-1) - sum p_i (r_i - (U^T beta)_i)^2
//!                              - sum p_i k_ii + tr(A A^T)]
//! ```
//!
//! and the kernel's vector-Jacobian products carry `dF/dK`, `dF/dU`, `dF/dk_ii` to the kernel
//! hyperparameters and `Z` (`K_mm` depends on `Z` through both arguments). The jitter is held
//! fixed (it is not a parameter); if the Cholesky of `K_mm` needs a larger jitter (see
//! [`crate::linalg::Cholesky::with_jitter`]) the bound and its gradient are those of the jitter
//! actually used, reported in [`BoundGrad::jitter_used`] and [`Posterior::jitter`].
//!
//! # Noise parametrisation
//!
//! `sigma^2 = noise_floor + exp(log_noise)`: the floor (config-set, may be 0) keeps the
//! exploration noise of a policy from collapsing. The optimiser works on `log_noise`.

mod blocked;
mod bound;
mod data;
mod gradient;
mod params;
mod posterior;
mod sparse_gp;
mod workspace;

pub use crate::error::GpError;
pub use data::WeightedData;
pub use gradient::BoundGrad;
pub use posterior::{Posterior, Prediction};
pub use sparse_gp::SparseGp;
pub use workspace::Workspace;

#[cfg(test)]
pub(crate) mod tests;

#[cfg(test)]
mod props;
