//! The registry of everything a config can name by `type`: environments, action and
//! duration policies, learners, kernels and return transforms, each with a one-line
//! description. `stps list` prints it, and config errors use it to point at the field
//! below a `type` table.
//!
//! A type is named in configs by its `#[typetag::serde(name = "...")]` line; the
//! [`register!`](crate::register) line beside it adds its description here:
//!
//! ```ignore
//! #[typetag::serde(name = "water-tank")]
//! impl EnvSpec for WaterTankSpec { /* ... */ }
//! gpstps_core::register!(Env WaterTankSpec as "water-tank": "a tank with a noisy level sensor";
//!     example = WaterTankSpec::default());
//! ```

use crate::path::{FieldPath, PathSegment};
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::fmt;

#[doc(hidden)]
pub use inventory;

/// What a registered type is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Kind {
    /// An environment (`[env]`, an [`EnvSpec`](crate::EnvSpec)).
    Env,
    /// An action policy (`action`, a [`PolicySpec`](crate::PolicySpec)).
    Policy,
    /// A duration policy (`duration`, a [`DurationSpec`](crate::DurationSpec)).
    Duration,
    /// A learner (`learner`, a [`LearnerSpec`](crate::LearnerSpec)).
    Learner,
    /// A kernel of a GP (`kernel`).
    Kernel,
    /// A return-weight transform (`transform`, a [`ReturnTransform`](crate::ReturnTransform)).
    Transform,
}

impl Kind {
    /// Every kind, in listing order.
    pub const ALL: [Kind; 6] = [
        Kind::Env,
        Kind::Policy,
        Kind::Duration,
        Kind::Learner,
        Kind::Kernel,
        Kind::Transform,
    ];

    /// The plural used by `stps list` (`envs`, `policies`, `durations`, `learners`,
    /// `kernels`, `transforms`).
    pub fn plural(self) -> &'static str {
        match self {
            Kind::Env => "envs",
            Kind::Policy => "policies",
            Kind::Duration => "durations",
            Kind::Learner => "learners",
            Kind::Kernel => "kernels",
            Kind::Transform => "transforms",
        }
    }

    /// The kind's name in a [`register!`](crate::register) line (`Env`, `Policy`, ...).
    pub fn macro_name(self) -> &'static str {
        match self {
            Kind::Env => "Env",
            Kind::Policy => "Policy",
            Kind::Duration => "Duration",
            Kind::Learner => "Learner",
            Kind::Kernel => "Kernel",
            Kind::Transform => "Transform",
        }
    }

    /// The kind a plural names (see [`Kind::plural`]).
    pub fn from_plural(s: &str) -> Option<Kind> {
        Kind::ALL.into_iter().find(|k| k.plural() == s)
    }

    /// The kind of a `type` table found under the config key `key` (`env` and `inner` for
    /// environments and wrapped ones, `action`, `duration`, `learner`, `kernel`,
    /// `transform`).
    pub fn of_key(key: &str) -> Option<Kind> {
        match key {
            "env" | "inner" => Some(Kind::Env),
            "action" => Some(Kind::Policy),
            "duration" => Some(Kind::Duration),
            "learner" => Some(Kind::Learner),
            "kernel" => Some(Kind::Kernel),
            "transform" => Some(Kind::Transform),
            _ => None,
        }
    }
}

impl fmt::Display for Kind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Kind::Env => "environment",
            Kind::Policy => "action policy",
            Kind::Duration => "duration policy",
            Kind::Learner => "learner",
            Kind::Kernel => "kernel",
            Kind::Transform => "return transform",
        })
    }
}

/// Where in a table deserialisation failed, and why.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FieldError {
    /// The path below the table, e.g. `transform.epsilon` (empty: the table itself).
    pub path: FieldPath,
    /// The error.
    pub message: String,
}

/// A `serde_path_to_error` path as a [`FieldPath`].
pub fn segments(path: &serde_path_to_error::Path) -> FieldPath {
    let segments = path
        .iter()
        .filter_map(|seg| match seg {
            serde_path_to_error::Segment::Map { key } => Some(PathSegment::Key(key.clone())),
            serde_path_to_error::Segment::Seq { index } => Some(PathSegment::Index(*index)),
            serde_path_to_error::Segment::Enum { variant } => {
                Some(PathSegment::Key(variant.clone()))
            }
            serde_path_to_error::Segment::Unknown => None,
        })
        .collect();
    FieldPath(segments)
}

/// A registered type.
pub struct Registration {
    /// What it is.
    pub kind: Kind,
    /// Its `type` name in configs (the name of its `#[typetag::serde]` line).
    pub name: &'static str,
    /// One line for listings.
    pub description: &'static str,
    /// Deserialise a table (without its `type` key) as this type, for the exact path of
    /// an error below it.
    pub check: fn(toml::Value) -> Result<(), FieldError>,
    /// Its settings with every default filled in, if it has defaults for all of them.
    pub example: Option<fn() -> Option<toml::Value>>,
}

inventory::collect!(Registration);

/// [`Registration::check`] for a type `T`.
pub fn check_as<T: DeserializeOwned>(value: toml::Value) -> Result<(), FieldError> {
    serde_path_to_error::deserialize::<_, T>(value)
        .map(|_| ())
        .map_err(|e| FieldError {
            path: segments(e.path()),
            message: e.into_inner().message().trim().to_string(),
        })
}

/// [`Registration::example`] for a value.
pub fn example_of<T: Serialize>(value: &T) -> Option<toml::Value> {
    toml::Value::try_from(value).ok()
}

/// Whether a type named `name` is registered as a `kind`.
pub fn is_registered(kind: Kind, name: &str) -> bool {
    inventory::iter::<Registration>
        .into_iter()
        .any(|r| r.kind == kind && r.name == name)
}

/// Every registered type (of `kind`, or all), by kind then name.
pub fn registered(kind: Option<Kind>) -> Vec<&'static Registration> {
    let mut all: Vec<&'static Registration> = inventory::iter::<Registration>
        .into_iter()
        .filter(|r| kind.is_none_or(|k| r.kind == k))
        .collect();
    all.sort_by_key(|r| (r.kind, r.name));
    all
}

/// The registered type named `name` (of `kind`, if given and one of that kind exists).
pub fn find(kind: Option<Kind>, name: &str) -> Option<&'static Registration> {
    let named: Vec<&'static Registration> = inventory::iter::<Registration>
        .into_iter()
        .filter(|r| r.name == name)
        .collect();
    kind.and_then(|k| named.iter().copied().find(|r| r.kind == k))
        .or_else(|| named.first().copied())
}

/// Register a type for `stps list` and precise config errors (see the [module
/// docs](crate::registry)):
///
/// ```ignore
/// gpstps_core::register!(Env MyTaskSpec as "my-task": "walk to the goal");
/// gpstps_core::register!(Policy MyPolicySpec as "my_policy": "...";
///     example = MyPolicySpec::default());
/// ```
///
/// The kind is one of `Env`, `Policy`, `Duration`, `Learner`, `Kernel`, `Transform`, and the
/// type is the one a config deserialises into (an [`EnvSpec`](crate::EnvSpec), a
/// [`PolicySpec`](crate::PolicySpec), ...). The name must be the one of the type's
/// `#[typetag::serde(name = ...)]` line; a config that names a type which is not registered
/// is refused with the line to add. `example` gives settings with every default filled in,
/// for listings.
#[macro_export]
macro_rules! register {
    ($kind:ident $ty:ty as $name:literal : $description:literal
        $(; example = $example:expr)? $(;)?) => {
        $crate::registry::inventory::submit! {
            $crate::registry::Registration {
                kind: $crate::registry::Kind::$kind,
                name: $name,
                description: $description,
                check: $crate::registry::check_as::<$ty>,
                example: $crate::__register_example!($ty $(, $example)?),
            }
        }
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __register_example {
    ($ty:ty) => {
        None
    };
    ($ty:ty, $example:expr) => {
        Some(|| {
            let value: $ty = $example;
            $crate::registry::example_of(&value)
        })
    };
}
