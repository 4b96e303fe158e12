//! Sparse GP models and the GP policies of GPSTPS, with the variational
//! policy-search learner.
//!
//! - [`sgp`]: the weighted collapsed sparse-GP bound (docs/method.md), its analytic
//!   gradients, the optimal q(u) and predictions; [`linalg`]: Cholesky with
//!   jitter escalation; [`optimise`]: L-BFGS (argmin) on the bound.
//! - [`model`]: the GP shared by every GP policy, and [`scaling`]: the input standardisation,
//!   initial values and relative bounds of its data-driven form; [`binary`], [`duration`],
//!   [`continuous`], [`categorical`], [`categorical_duration`]: the policies (`gp_binary`,
//!   `gp_duration`, `gp_continuous`, `gp_categorical`, `gp_categorical_duration`).
//! - [`learner`]: return-weighted variational policy search (`variational`); [`credit`]:
//!   per-decision credit (`advantage`).
//!
//! Each policy and learner comes as its settings (`...Spec`, what a config names) and the
//! policy or learner they build, which holds the checked settings and the learned state.
//! - [`inspect`]: the backend of `stps gp FILE.json`.

#![warn(missing_docs)]

pub mod binary;
pub mod categorical;
pub mod categorical_duration;
pub mod continuous;
pub mod credit;
pub mod duration;
mod error;
pub mod inspect;
pub mod learner;
pub mod linalg;
pub mod model;
pub mod optimise;
pub mod scaling;
pub mod sgp;

pub use binary::{GpBinaryPolicy, GpBinarySpec};
pub use categorical::{GpCategoricalPolicy, GpCategoricalSpec};
pub use categorical_duration::{GpCategoricalDurationPolicy, GpCategoricalDurationSpec};
pub use continuous::{GpContinuousPolicy, GpContinuousSpec};
pub use credit::{AdvantageLearner, AdvantageSpec};
pub use duration::{DurationTarget, GpDurationPolicy, GpDurationSpec};
pub use error::GpError;
pub use inspect::evaluate_json;
pub use learner::{VariationalLearner, VariationalSpec};
pub use model::{FittedGp, GpModel, GpSettings};
pub use optimise::{fit_sparse_gp, FitOptions, FitOutcome, FitStop, PositiveTransform};
pub use scaling::{DataScales, InputScaling, TargetScale};
pub use sgp::{BoundGrad, Posterior, Prediction, SparseGp, WeightedData, Workspace};

/// Does nothing; calling it makes sure this crate (and its `typetag`
/// registrations of policies, kernels and learners) is linked into the binary.
pub fn link() {}

// The kernels crate knows nothing of the core's registry; its kernels are registered here,
// where the GP models that use them live.
gpstps_core::register!(Kernel gpstps_kernels::SquaredExponentialArd as "se_ard":
    "squared exponential with one lengthscale per input dimension (ARD); settings: variance, lengthscales");
gpstps_core::register!(Kernel gpstps_kernels::Matern52Ard as "matern52_ard":
    "Matérn 5/2 with one lengthscale per input dimension (ARD); settings: variance, lengthscales");
