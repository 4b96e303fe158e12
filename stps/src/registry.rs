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
    /// An action policy (`action`, a [`Policy`](crate::Policy)).
    Policy,
    /// A duration policy (`duration`, a [`DurationPolicy`](crate::DurationPolicy)).
    Duration,
    /// A learner (`learner`, a [`Learner`](crate::Learner)).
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
    pub path: Vec<PathSegment>,
    /// The error.
    pub message: String,
}

/// One step of a path into a config.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum PathSegment {
    /// A table key.
    Key(String),
    /// An array index.
    Index(usize),
}

/// The path as a config user writes it: `methods[0].learner.transform`.
pub fn path_string(path: &[PathSegment]) -> String {
    let mut s = String::new();
    for seg in path {
        match seg {
            PathSegment::Key(k) => {
                if !s.is_empty() {
                    s.push('.');
                }
                s.push_str(k);
            }
            PathSegment::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    s
}

/// The segments of a `serde_path_to_error` path.
pub fn segments(path: &serde_path_to_error::Path) -> Vec<PathSegment> {
    path.iter()
        .filter_map(|seg| match seg {
            serde_path_to_error::Segment::Map { key } => Some(PathSegment::Key(key.clone())),
            serde_path_to_error::Segment::Seq { index } => Some(PathSegment::Index(*index)),
            serde_path_to_error::Segment::Enum { variant } => {
                Some(PathSegment::Key(variant.clone()))
            }
            serde_path_to_error::Segment::Unknown => None,
        })
        .collect()
}

/// A registered type.
pub struct Registration {
    /// What it is.
    pub kind: Kind,
    /// Its `type` name in configs (the name of its `#[typetag::serde]` line).
    pub name: &'static str,
    /// One line for listings.
    pub description: &'static str,
    /// Fields of its serialised form that hold learned or prepared state (a saved
    /// agent's), never set in a config: left out of the fields an error offers.
    pub learned_state: &'static [&'static str],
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
/// gpstps_core::register!(Policy MyPolicy as "my_policy": "...";
///     learned = ["fitted"]; example = MyPolicy::default());
/// ```
///
/// The kind is one of `Env`, `Policy`, `Duration`, `Learner`, `Kernel`, `Transform`; the
/// name must be the one of the type's `#[typetag::serde(name = ...)]` line. `learned`
/// lists fields of saved state that a config never sets; `example` gives settings with
/// every default filled in, for listings.
#[macro_export]
macro_rules! register {
    ($kind:ident $ty:ty as $name:literal : $description:literal
        $(; learned = [$($learned:literal),* $(,)?])?
        $(; example = $example:expr)? $(;)?) => {
        $crate::registry::inventory::submit! {
            $crate::registry::Registration {
                kind: $crate::registry::Kind::$kind,
                name: $name,
                description: $description,
                learned_state: &[$($($learned),*)?],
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
