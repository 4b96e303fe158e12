//! Summary statistics used across the core: the workspace's one mean and standard deviation,
//! from the results format (an empty slice gives `(0, 0)`, see [`mean_std`]).

pub use gpstps_format::{mean_std, mean_variance};
