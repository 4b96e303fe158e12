//! [`impl_stationary_kernel!`](crate::impl_stationary_kernel), which turns a
//! [`Profile`](super::Profile) into a registered [`Kernel`](crate::Kernel).

/// Defines a stationary ARD kernel from its radial [`Profile`]: the struct, its constructor,
/// its serde form and its [`Kernel`](crate::Kernel) implementation, registered under a config
/// name. Works from any crate that depends on `gpstps-kernels` (no direct `serde`, `typetag`
/// or `ndarray` dependency is needed).
///
/// What a user writes: a unit struct implementing [`Profile`] (only
/// [`Profile::value_and_deriv`] is required; `g(0)` must be 1 and `dg/ds` finite at `s = 0`),
/// then one macro call naming the kernel struct, its config name and its profile:
///
/// ```
/// use gpstps_kernels::stationary::Profile;
///
/// /// Matérn-3/2: `g(s) = (1 + sqrt3 r) exp(-sqrt3 r)`, `r = sqrt(s)`.
/// pub struct Matern32;
///
/// impl Profile for Matern32 {
///     fn value_and_deriv(s: f64) -> (f64, f64) {
///         let r = s.max(0.0).sqrt();
///         let e = (-3f64.sqrt() * r).exp();
///         // dg/ds = -3/2 exp(-sqrt3 r): finite at r = 0.
///         ((1.0 + 3f64.sqrt() * r) * e, -1.5 * e)
///     }
/// }
///
/// gpstps_kernels::impl_stationary_kernel! {
///     /// Matérn-3/2 ARD kernel (`type = "matern32_ard"` in a config).
///     pub struct Matern32Ard {
///         name: "matern32_ard",
///         profile: Matern32,
///     }
/// }
///
/// fn main() {
///     use gpstps_kernels::Kernel;
///     let k = Matern32Ard::new(1.0, vec![0.5, 2.0]).unwrap();
///     assert!(gpstps_kernels::check::check_kernel(&k, &Default::default()).is_ok());
///     // Configs name it by `name`, with the raw values of every stationary kernel.
///     let json = r#"{"type": "matern32_ard", "variance": 1.0, "lengthscales": [0.5]}"#;
///     let k: Box<dyn Kernel> = serde_json::from_str(json).unwrap();
///     assert_eq!(k.lengthscales(), &[0.5]);
/// }
/// ```
///
/// The struct gets `Debug`, `Clone` and `PartialEq`, a private field holding a
/// [`Stationary`], and `pub fn new(variance: f64, lengthscales: Vec<f64>) -> Result<Self,
/// KernelError>`. It serialises as every stationary kernel does (see [`StationaryRaw`]):
/// `{ type = "<name>", variance = ..., lengthscales = [...] }`. Its hyperparameters are
/// `[log v, log l_1, ..., log l_D]`. The crate that defines it must be linked into the binary
/// that reads configs (call any function of it, as the workspace's `link()` functions do), or
/// its name is unknown there. Check a new profile with
/// [`check_kernel`](crate::check::check_kernel).
///
/// [`Profile`]: crate::stationary::Profile
/// [`Profile::value_and_deriv`]: crate::stationary::Profile::value_and_deriv
/// [`Stationary`]: crate::stationary::Stationary
/// [`StationaryRaw`]: crate::stationary::StationaryRaw
#[macro_export]
macro_rules! impl_stationary_kernel {
    (
        $(#[$meta:meta])*
        $vis:vis struct $ty:ident {
            name: $name:literal,
            profile: $profile:ty $(,)?
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, PartialEq)]
        $vis struct $ty {
            core: $crate::stationary::Stationary,
        }

        impl $ty {
            /// Builds the kernel from a positive finite variance and positive finite
            /// lengthscales (one per input dimension, or a single one to be broadcast later by
            /// `Kernel::resize`).
            pub fn new(
                variance: f64,
                lengthscales: ::std::vec::Vec<f64>,
            ) -> ::core::result::Result<Self, $crate::KernelError> {
                ::core::result::Result::Ok(Self {
                    core: $crate::stationary::Stationary::new(variance, &lengthscales)?,
                })
            }
        }

        // typetag's expansion names `typetag::...` at this site: the `use` makes it resolve to
        // this crate's typetag, so the caller needs no typetag dependency of its own (and
        // cannot register into another version's registry).
        const _: () = {
            use $crate::__private::typetag;
            use $crate::__private::ndarray::{Array1, Array2, ArrayView1, ArrayView2, ArrayViewMut2};

            impl $crate::__private::serde::Serialize for $ty {
                fn serialize<S>(&self, serializer: S) -> ::core::result::Result<S::Ok, S::Error>
                where
                    S: $crate::__private::serde::Serializer,
                {
                    $crate::__private::serde::Serialize::serialize(&self.core.to_raw(), serializer)
                }
            }

            impl<'de> $crate::__private::serde::Deserialize<'de> for $ty {
                fn deserialize<D>(deserializer: D) -> ::core::result::Result<Self, D::Error>
                where
                    D: $crate::__private::serde::Deserializer<'de>,
                {
                    let raw = <$crate::stationary::StationaryRaw as $crate::__private::serde::Deserialize<'de>>::deserialize(deserializer)?;
                    $crate::stationary::Stationary::from_raw(&raw)
                        .map(|core| Self { core })
                        .map_err(<D::Error as $crate::__private::serde::de::Error>::custom)
                }
            }

            #[typetag::serde(name = $name)]
            impl $crate::Kernel for $ty {
                fn input_dim(&self) -> usize {
                    self.core.input_dim()
                }
                fn n_params(&self) -> usize {
                    self.core.n_params()
                }
                fn params(&self) -> ::std::vec::Vec<f64> {
                    self.core.params()
                }
                fn set_params(&mut self, params: &[f64]) -> ::core::result::Result<(), $crate::KernelError> {
                    self.core.set_params(params)
                }
                fn param_names(&self) -> ::std::vec::Vec<::std::string::String> {
                    self.core.param_names()
                }
                fn variance(&self) -> f64 {
                    self.core.variance()
                }
                fn lengthscales(&self) -> &[f64] {
                    self.core.lengthscales()
                }
                fn log_variance_index(&self) -> ::core::option::Option<usize> {
                    ::core::option::Option::Some(0)
                }
                fn log_lengthscale_indices(&self) -> ::std::vec::Vec<usize> {
                    (1..=self.core.input_dim()).collect()
                }
                fn resize(&mut self, input_dim: usize) -> ::core::result::Result<(), $crate::KernelError> {
                    self.core.resize(input_dim)
                }
                fn eval(&self, a: &[f64], b: &[f64]) -> ::core::result::Result<f64, $crate::KernelError> {
                    self.core.eval::<$profile>(a, b)
                }
                fn matrix_into(
                    &self,
                    x1: ArrayView2<f64>,
                    x2: ArrayView2<f64>,
                    out: ArrayViewMut2<f64>,
                ) -> ::core::result::Result<(), $crate::KernelError> {
                    self.core.matrix_into::<$profile>(x1, x2, out)
                }
                fn diag(
                    &self,
                    x: ArrayView2<f64>,
                ) -> ::core::result::Result<Array1<f64>, $crate::KernelError> {
                    self.core.diag(x)
                }
                fn param_vjp(
                    &self,
                    x1: ArrayView2<f64>,
                    x2: ArrayView2<f64>,
                    dk: ArrayView2<f64>,
                ) -> ::core::result::Result<::std::vec::Vec<f64>, $crate::KernelError> {
                    self.core.param_vjp::<$profile>(x1, x2, dk)
                }
                fn diag_param_vjp(
                    &self,
                    x: ArrayView2<f64>,
                    ddiag: ArrayView1<f64>,
                ) -> ::core::result::Result<::std::vec::Vec<f64>, $crate::KernelError> {
                    self.core.diag_param_vjp(x, ddiag)
                }
                fn input_vjp(
                    &self,
                    x1: ArrayView2<f64>,
                    x2: ArrayView2<f64>,
                    dk: ArrayView2<f64>,
                ) -> ::core::result::Result<Array2<f64>, $crate::KernelError> {
                    self.core.input_vjp::<$profile>(x1, x2, dk)
                }
                fn fused_vjp(
                    &self,
                    x1: ArrayView2<f64>,
                    x2: ArrayView2<f64>,
                    values: ArrayView2<f64>,
                    dk: ArrayView2<f64>,
                ) -> ::core::result::Result<(::std::vec::Vec<f64>, Array2<f64>), $crate::KernelError> {
                    self.core.fused_vjp::<$profile>(x1, x2, values, dk)
                }
            }
        };
    };
}
