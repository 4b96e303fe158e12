//! `--set KEY=VALUE`: config settings changed from the command line (and by the points of a
//! sweep), applied to the config's TOML document before it is parsed, so that a bad key or
//! value gets the same field-level error as a bad config file.
//!
//! `KEY` is a dotted path (`iterations`, `env.sensor_std`,
//! `methods[0].action.gp.optimiser.lengthscale_bounds`); in an array of tables whose entries
//! have a `name`, an entry is addressed by its name (`methods.gpstps.learner.transform.epsilon`)
//! or by its index (`methods[0]`, `methods.0`). `VALUE` is a TOML value (`0.5`, `[0.3, 10]`,
//! `"state"`, `{ type = "reps", epsilon = 0.8 }`); a bare word that is not one (`crane`,
//! `state_action`) is taken as a string. Missing tables on the way are created, so that a
//! setting the file leaves at its default can be set.

use gpstps_core::config::ExperimentConfig;
use gpstps_core::diagnose;
use gpstps_core::error::{ConfigError, ExperimentError};
use gpstps_core::path::{FieldPath, PathSegment};
use std::fmt;
use std::str::FromStr;

/// One `--set KEY=VALUE`.
#[derive(Clone, Debug, PartialEq)]
pub struct Override {
    /// The key as written.
    pub key: String,
    /// The value, parsed.
    pub value: toml::Value,
}

impl Override {
    /// The override of `key` by `value`.
    pub fn new(key: &str, value: toml::Value) -> Self {
        Override {
            key: key.to_string(),
            value,
        }
    }

    /// `KEY=VALUE` with the value written as TOML, as `--set` takes it back.
    pub fn argument(&self) -> String {
        format!("{}={}", self.key, inline_value(&self.value))
    }
}

impl fmt::Display for Override {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.argument())
    }
}

/// A value as one line of TOML (a table inline).
pub fn inline_value(value: &toml::Value) -> String {
    match value {
        toml::Value::Table(t) => {
            let fields: Vec<String> = t
                .iter()
                .map(|(k, v)| format!("{} = {}", inline_key(k), inline_value(v)))
                .collect();
            if fields.is_empty() {
                "{}".into()
            } else {
                format!("{{ {} }}", fields.join(", "))
            }
        }
        toml::Value::Array(items) => {
            let items: Vec<String> = items.iter().map(inline_value).collect();
            format!("[{}]", items.join(", "))
        }
        other => other.to_string(),
    }
}

fn inline_key(key: &str) -> String {
    if !key.is_empty()
        && key
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        key.to_string()
    } else {
        toml::Value::String(key.to_string()).to_string()
    }
}

/// Why a `--set` argument cannot be read at all (before any config is seen).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("`--set {argument}`: {message}")]
pub struct OverrideSyntaxError {
    /// The argument as given.
    pub argument: String,
    /// What is wrong with it.
    pub message: String,
}

impl FromStr for Override {
    type Err = OverrideSyntaxError;

    fn from_str(argument: &str) -> Result<Self, Self::Err> {
        let bad = |message: String| OverrideSyntaxError {
            argument: argument.to_string(),
            message,
        };
        let Some((key, value)) = argument.split_once('=') else {
            return Err(bad("expected KEY=VALUE, e.g. `iterations=20`".into()));
        };
        let key = key.trim();
        check_key(key).map_err(bad)?;
        let value = parse_value(value.trim()).map_err(bad)?;
        Ok(Override::new(key, value))
    }
}

/// A key must be a path of keys and indices that reads back as written (`a..b`, `a[x]` and
/// `a.` are not).
fn check_key(key: &str) -> Result<(), String> {
    if key.is_empty() {
        return Err("the key is empty (expected KEY=VALUE)".into());
    }
    let path = FieldPath::dotted(key);
    let ok_chars = key
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || "_-.[]".contains(c));
    if !ok_chars || path.is_empty() || path.to_string() != key {
        return Err(format!(
            "`{key}` is not a dotted path of keys and indices (e.g. \
             `methods.gpstps.learner.transform.epsilon` or `methods[0].name`)"
        ));
    }
    Ok(())
}

/// A value as TOML, or a bare word as a string.
pub fn parse_value(text: &str) -> Result<toml::Value, String> {
    if text.is_empty() {
        return Err("the value is empty (write a string as `KEY='\"\"'`)".into());
    }
    match format!("value = {text}").parse::<toml::Table>() {
        // Exactly one value: `1\nother = 2` would hide a second key.
        Ok(mut t) if t.len() == 1 => t
            .remove("value")
            .ok_or_else(|| format!("`{text}` is not one TOML value")),
        Ok(_) => Err(format!("`{text}` is more than one TOML value")),
        Err(e) => {
            let word = text.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
                && text
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || "_-.".contains(c));
            if word {
                Ok(toml::Value::String(text.to_string()))
            } else {
                Err(format!(
                    "`{text}` is not a TOML value ({}); a string that is not one word needs \
                     quotes, e.g. KEY='\"a b\"'",
                    first_line(&e.to_string())
                ))
            }
        }
    }
}

fn first_line(text: &str) -> String {
    text.lines()
        .map(str::trim)
        .find(|l| !l.is_empty() && !l.starts_with("-->") && !l.starts_with('|'))
        .unwrap_or("")
        .to_string()
}

/// Where an override landed in the document: its full path (`methods[0]...`).
#[derive(Clone, Debug, PartialEq)]
pub struct Applied {
    /// The override.
    pub from: Override,
    /// The path it set, with names resolved to indices.
    pub path: FieldPath,
}

/// Apply `overrides` in order to the TOML document `doc`. An override whose path does not
/// exist and cannot be made (through a value that is not a table, an entry that is not
/// there) is an error at the deepest part of its path that exists.
pub fn apply(doc: &mut toml::Value, overrides: &[Override]) -> Result<Vec<Applied>, ConfigError> {
    overrides
        .iter()
        .map(|o| {
            let path = set(doc, o)?;
            Ok(Applied {
                from: o.clone(),
                path,
            })
        })
        .collect()
}

fn kind_of(value: &toml::Value) -> &'static str {
    match value {
        toml::Value::String(_) => "a string",
        toml::Value::Integer(_) => "an integer",
        toml::Value::Float(_) => "a float",
        toml::Value::Boolean(_) => "a boolean",
        toml::Value::Datetime(_) => "a date",
        toml::Value::Array(_) => "an array",
        toml::Value::Table(_) => "a table",
    }
}

/// The entry of `items` that `key` names: an index, or the entry whose `name` is `key`.
fn entry_index(
    items: &[toml::Value],
    key: &str,
    at: &FieldPath,
    o: &Override,
) -> Result<usize, ConfigError> {
    if let Ok(i) = key.parse::<usize>() {
        return check_index(items, i, at, o);
    }
    let names: Vec<&str> = items
        .iter()
        .filter_map(|v| v.get("name").and_then(|n| n.as_str()))
        .collect();
    if let Some(i) = items
        .iter()
        .position(|v| v.get("name").and_then(|n| n.as_str()) == Some(key))
    {
        return Ok(i);
    }
    let mut message = if names.is_empty() {
        format!("`--set {o}`: `{key}` is not an index and the entries have no `name` to match it")
    } else {
        format!(
            "`--set {o}`: there is no entry named `{key}` (there are {})",
            names
                .iter()
                .map(|n| format!("`{n}`"))
                .collect::<Vec<_>>()
                .join(", ")
        )
    };
    if let Some(best) = closest(key, names.iter().copied()) {
        message.push_str(&format!("; did you mean `{best}`?"));
    }
    if key.starts_with("gpps-d") && at.to_string() == "methods" {
        message.push_str(
            " The `gpps-d<d>` methods of `fixed_durations` are copies of the first method, \
             made after the overrides: set the first method's field instead",
        );
    }
    Err(ConfigError::at(at.clone(), message))
}

/// Whether setting `key` of `items` to `value` adds an entry: `value` is a table without a
/// different `name`, `key` is not an index, and the entries have names, none of them `key`.
fn new_named_entry(items: &[toml::Value], key: &str, value: &toml::Value) -> bool {
    let named = |v: &toml::Value| v.get("name").and_then(|n| n.as_str()).map(str::to_string);
    value
        .as_table()
        .is_some_and(|t| t.get("name").is_none_or(|n| n.as_str() == Some(key)))
        && key.parse::<usize>().is_err()
        && !items.is_empty()
        && items.iter().all(|v| named(v).is_some())
        && items.iter().all(|v| named(v).as_deref() != Some(key))
}

fn check_index(
    items: &[toml::Value],
    i: usize,
    at: &FieldPath,
    o: &Override,
) -> Result<usize, ConfigError> {
    if i < items.len() {
        Ok(i)
    } else {
        Err(ConfigError::at(
            at.clone(),
            format!(
                "`--set {o}`: index {i} is past the end ({} entries)",
                items.len()
            ),
        ))
    }
}

/// Set one override; returns the resolved path.
fn set(doc: &mut toml::Value, o: &Override) -> Result<FieldPath, ConfigError> {
    let segments = FieldPath::dotted(&o.key).0;
    let mut resolved = FieldPath::default();
    let mut here = doc;
    let last = segments.len().saturating_sub(1);
    for (n, seg) in segments.iter().enumerate() {
        let final_step = n == last;
        here = match (here, seg) {
            (toml::Value::Table(t), PathSegment::Key(k)) => {
                resolved = resolved.join(k);
                if final_step {
                    t.insert(k.clone(), o.value.clone());
                    return Ok(resolved);
                }
                t.entry(k.clone())
                    .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            }
            (toml::Value::Array(items), PathSegment::Key(k))
                if final_step && new_named_entry(items, k, &o.value) =>
            {
                // A whole table under a name no entry has: a new entry of that name (a
                // method added by a sweep point).
                let mut entry = o.value.as_table().cloned().unwrap_or_default();
                entry.insert("name".into(), toml::Value::String(k.clone()));
                items.push(toml::Value::Table(entry));
                return Ok(resolved.index(items.len() - 1));
            }
            (toml::Value::Array(items), seg) => {
                let i = match seg {
                    PathSegment::Index(i) => check_index(items, *i, &resolved, o)?,
                    PathSegment::Key(k) => entry_index(items, k, &resolved, o)?,
                };
                resolved = resolved.index(i);
                if final_step {
                    items[i] = o.value.clone();
                    return Ok(resolved);
                }
                &mut items[i]
            }
            (toml::Value::Table(_), PathSegment::Index(i)) => {
                return Err(ConfigError::at(
                    resolved,
                    format!("`--set {o}`: a table has keys, not an index [{i}]"),
                ))
            }
            (other, _) => {
                return Err(ConfigError::at(
                    resolved,
                    format!(
                        "`--set {o}`: this is {}, which has no field to set",
                        kind_of(other)
                    ),
                ))
            }
        };
    }
    // An empty key is refused when the argument is read.
    Err(ConfigError::whole(format!("`--set {o}`: the key is empty")))
}

/// The name closest to `key` (Jaro similarity above 0.7, as clap suggests subcommands).
pub fn closest<'a>(key: &str, names: impl Iterator<Item = &'a str>) -> Option<&'a str> {
    names
        .map(|n| (strsim::jaro(key, n), n))
        .filter(|(s, n)| *s > 0.7 && *n != key)
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, n)| n)
}

/// Parse the config `text` with `overrides` applied: the same checks and errors as
/// [`ExperimentConfig::from_toml`], an error at a field an override set naming that
/// override, and any other pointing at its line in `text`.
pub fn config_with_overrides(
    text: &str,
    overrides: &[Override],
) -> Result<ExperimentConfig, ExperimentError> {
    if overrides.is_empty() {
        return ExperimentConfig::from_toml(text);
    }
    let mut doc = toml::Value::Table(
        text.parse()
            .map_err(|e: toml::de::Error| ConfigError::whole(e.to_string().trim().to_string()))?,
    );
    let applied = apply(&mut doc, overrides).map_err(|mut e| {
        e.line = diagnose::line_of(text, e.path.segments());
        ExperimentError::Config(e)
    })?;
    let merged = toml::to_string(&doc).map_err(|e| {
        ConfigError::whole(format!(
            "the config with its overrides cannot be written: {e}"
        ))
    })?;
    ExperimentConfig::from_toml(&merged).map_err(|e| match e {
        ExperimentError::Config(c) => ExperimentError::Config(relocate(c, text, &applied)),
        other => other,
    })
}

/// A config error of the merged document, pointed at the override that set its field, or
/// at its line in the file.
fn relocate(mut e: ConfigError, text: &str, applied: &[Applied]) -> ConfigError {
    // The last override at or above the field (a later one replaces an earlier one).
    let set_by = applied
        .iter()
        .rev()
        .find(|a| e.path.segments().starts_with(a.path.segments()));
    match set_by {
        Some(a) => {
            e.line = None;
            if let Some(best) = unknown_field_suggestion(&e) {
                e.message.push_str(&format!("; did you mean `{best}`?"));
            }
            e.message
                .push_str(&format!(" (set by `--set {}`)", a.from.argument()));
        }
        None => e.line = diagnose::line_of(text, e.path.segments()),
    }
    e
}

/// For serde's "unknown field `x`, expected one of `a`, `b`", the expected field closest to
/// `x`.
fn unknown_field_suggestion(e: &ConfigError) -> Option<String> {
    let rest = e.message.strip_prefix("unknown field `")?;
    let (field, rest) = rest.split_once('`')?;
    let expected = rest.split_once("expected")?.1;
    let names: Vec<&str> = expected
        .split('`')
        .enumerate()
        .filter(|(i, _)| i % 2 == 1)
        .map(|(_, n)| n)
        .collect();
    if names.len() < 2 {
        // A single expected field is named by the message already.
        return None;
    }
    closest(field, names.into_iter()).map(str::to_string)
}

#[cfg(test)]
mod tests {
    use super::*;

    const CONFIG: &str = include_str!("../experiments/crane-setting2.toml");

    fn set(args: &[&str]) -> Result<ExperimentConfig, ExperimentError> {
        crate::link_all();
        let overrides: Vec<Override> = args.iter().map(|a| a.parse().unwrap()).collect();
        config_with_overrides(CONFIG, &overrides)
    }

    /// The config's canonical form as TOML text.
    fn canonical(cfg: &ExperimentConfig) -> toml::Value {
        cfg.to_toml_value().unwrap()
    }

    #[test]
    fn values_are_toml_and_bare_words_are_strings() {
        let o: Override = "a.b=[0.3, 10]".parse().unwrap();
        assert_eq!(o.key, "a.b");
        assert_eq!(
            o.value,
            toml::Value::Array(vec![toml::Value::Float(0.3), toml::Value::Integer(10)])
        );
        let o: Override = "env.type=crane".parse().unwrap();
        assert_eq!(o.value, toml::Value::String("crane".into()));
        // `--set 'x="two words"'` in a shell.
        let o: Override = "x=\"two words\"".parse().unwrap();
        assert_eq!(o.value, toml::Value::String("two words".into()));
        let o: Override = "t={ type = \"reps\", epsilon = 0.5 }".parse().unwrap();
        assert_eq!(o.argument(), "t={ epsilon = 0.5, type = \"reps\" }");
        // The argument reads back as the same override.
        assert_eq!(o.argument().parse::<Override>().unwrap(), o);
        for (bad, says) in [
            ("iterations", "expected KEY=VALUE"),
            ("=3", "the key is empty"),
            ("a..b=1", "not a dotted path"),
            ("a[x]=1", "not a dotted path"),
            ("a b=1", "not a dotted path"),
            ("a=", "the value is empty"),
            ("a=[1,", "is not a TOML value"),
            ("a=two words", "is not a TOML value"),
            ("a=1\nb = 2", "more than one TOML value"),
        ] {
            let e = bad.parse::<Override>().unwrap_err().to_string();
            assert!(
                e.contains(says) && e.contains(&format!("`--set {bad}`")),
                "{bad}: {e}"
            );
        }
    }

    #[test]
    fn overrides_equal_the_same_edit_of_the_file() {
        let cfg = set(&[
            "methods.gpstps.learner.transform.epsilon=0.5",
            "iterations=20",
            "methods[0].action.gp.optimiser.lengthscale_bounds=[0.3,10]",
            "methods.0.duration.input=state",
            "base_seed=7",
        ])
        .unwrap();
        let edited = CONFIG
            .replace("epsilon = 0.8", "epsilon = 0.5")
            .replace("iterations = 40", "iterations = 20")
            .replace(
                "lengthscale_bounds = [0.3, 2.0], variance_bounds = [0.1, 1.0]",
                "lengthscale_bounds = [0.3, 10.0], variance_bounds = [0.1, 1.0]",
            )
            .replace("input = \"state_action\"", "input = \"state\"")
            .replace("seeds = 10", "seeds = 10\nbase_seed = 7");
        assert_ne!(edited, CONFIG);
        let expected = ExperimentConfig::from_toml(&edited).unwrap();
        assert_eq!(canonical(&cfg), canonical(&expected));
        assert_ne!(
            canonical(&cfg),
            canonical(&ExperimentConfig::from_toml(CONFIG).unwrap())
        );
        // Later overrides win; a table the file leaves out is made.
        let cfg = set(&[
            "iterations=3",
            "iterations=4",
            "policy_grid={ min = 0.0, max = 8.0, points = 5 }",
        ])
        .unwrap();
        assert_eq!(cfg.iterations, 4);
        assert_eq!(cfg.policy_grid.map(|g| g.points), Some(5));
        let cfg = set(&[
            "policy_grid.min=0.0",
            "policy_grid.max=2.0",
            "policy_grid.points=3",
        ])
        .unwrap();
        assert_eq!(cfg.grid().unwrap(), vec![0.0, 1.0, 2.0]);
    }

    #[test]
    fn errors_name_the_field_and_the_override() {
        let err = |args: &[&str]| set(args).unwrap_err().to_string();
        // A typo in a key: the full path, the closest valid key, the override.
        let e = err(&["methods.gpstps.learner.transform.epsilonn=0.5"]);
        assert!(
            e.contains("field `methods[0].learner.transform.epsilonn`")
                && e.contains("unknown field `epsilonn`, expected `epsilon`")
                && e.contains("(set by `--set methods.gpstps.learner.transform.epsilonn=0.5`)")
                && !e.contains("line "),
            "{e}"
        );
        let e = err(&["iteratons=20"]);
        assert!(
            e.contains("field `iteratons`") && e.contains("did you mean `iterations`?"),
            "{e}"
        );
        // A bad value: the same message as in a file, at the same path.
        let e = err(&["methods.gpstps.learner.transform.epsilon=\"big\""]);
        let in_file = ExperimentConfig::from_toml(&CONFIG.replace("0.8 }", "\"big\" }"))
            .unwrap_err()
            .to_string();
        let (file_path, file_message) = in_file
            .split_once("field ")
            .unwrap()
            .1
            .split_once(": ")
            .unwrap();
        assert!(
            e.contains(file_path) && e.contains(file_message),
            "{e}\n{in_file}"
        );
        let e = err(&["iterations=0"]);
        assert!(
            e.contains("field `iterations`: must be at least 1 (set by"),
            "{e}"
        );
        // An unknown method: its name, the config's methods and the closest.
        let e = err(&["methods.gpstsp.learner.replay_batches=2"]);
        assert!(
            e.contains("field `methods`")
                && e.contains("no entry named `gpstsp` (there are `gpstps`)")
                && e.contains("did you mean `gpstps`?"),
            "{e}"
        );
        let e = err(&["methods[3].name=x"]);
        assert!(e.contains("index 3 is past the end (1 entries)"), "{e}");
        let e = err(&["iterations.x=1"]);
        assert!(
            e.contains("field `iterations`") && e.contains("an integer"),
            "{e}"
        );
        // An error elsewhere in the file keeps its line in the file.
        let broken = CONFIG.replace("replay_batches = 1", "replay_batches = 1\nbogus = 1");
        let e = config_with_overrides(&broken, &["iterations=3".parse().unwrap()])
            .unwrap_err()
            .to_string();
        let line = broken.lines().position(|l| l == "bogus = 1").unwrap() + 1;
        assert!(
            e.contains(&format!("line {line}: field `methods[0].learner.bogus`")),
            "{e}"
        );
    }
}
