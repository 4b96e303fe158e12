//! Config errors that point at the field: its full path and the line of its key.
//!
//! A config names its parts by `type`, and `typetag` deserialises such a table through a
//! buffer that loses both the path below it and the position in the file. So an error is
//! located again: the table at the reported path is deserialised once more as the
//! registered type its `type` names ([`crate::registry`]), which gives the rest of the
//! path (and so on into nested `type` tables), and the path is then looked up in the
//! document's spans for its line.

use crate::error::ConfigError;
use crate::path::{FieldPath, PathSegment};
use crate::registry::{self, Kind};

fn child<'a>(value: &'a toml::Value, seg: &PathSegment) -> Option<&'a toml::Value> {
    match (value, seg) {
        (toml::Value::Table(t), PathSegment::Key(k)) => t.get(k),
        (toml::Value::Array(a), PathSegment::Index(i)) => a.get(*i),
        _ => None,
    }
}

fn at<'a>(value: &'a toml::Value, path: &[PathSegment]) -> Option<&'a toml::Value> {
    path.iter().try_fold(value, child)
}

/// The kind of a `type` table at `path`: from its key (the last key of the path).
fn kind_at(path: &[PathSegment]) -> Option<Kind> {
    path.iter().rev().find_map(|s| match s {
        PathSegment::Key(k) => Some(Kind::of_key(k)),
        PathSegment::Index(_) => None,
    })?
}

/// Locate a deserialisation error of `text` (already valid TOML) reported at `path`.
pub fn locate(text: &str, path: FieldPath, mut message: String) -> ConfigError {
    let mut path = path.0;
    let root: Option<toml::Value> = text.parse::<toml::Table>().ok().map(toml::Value::Table);
    if path.last() == Some(&PathSegment::Key("type".into())) && message.contains("unknown variant")
    {
        let kind = kind_at(&path[..path.len() - 1]);
        message.push_str(&format!(
            ". A `type` names a registered {} (`stps list` shows them): if the type is defined \
             in another crate, that crate is not linked into this program (depend on it and \
             call its `link()` before the config is read; see README, \"Your own task, \
             kernel, policy or learner, in your own crate\")",
            kind.map(|k| k.to_string()).unwrap_or_else(|| "type".into())
        ));
    }
    if let Some(root) = &root {
        // Descend through `type` tables while a registered type says more.
        for _ in 0..32 {
            let Some(toml::Value::Table(table)) = at(root, &path) else {
                break;
            };
            let Some(name) = table.get("type").and_then(|t| t.as_str()) else {
                break;
            };
            let kind = kind_at(&path);
            let Some(reg) = registry::find(kind, name) else {
                break;
            };
            let mut inner = table.clone();
            inner.remove("type");
            match (reg.check)(toml::Value::Table(inner)) {
                Ok(()) => break,
                Err(e) => {
                    message = e.message;
                    if e.path.is_empty() {
                        break;
                    }
                    path.extend(e.path.0);
                }
            }
        }
    }
    ConfigError {
        line: line_of(text, &path),
        path: FieldPath(path),
        message,
    }
}

/// The first `type` table of `text` that names a type deserialisation found (it is
/// implemented and linked) but no [`register!`](crate::register) line describes, as an
/// error at its `type` key: forgetting the line would otherwise leave the type out of
/// `stps list` and its errors without a line.
pub fn unregistered(text: &str) -> Option<ConfigError> {
    type Found = (Vec<PathSegment>, Kind, String);
    fn walk(value: &toml::Value, path: &mut Vec<PathSegment>) -> Option<Found> {
        match value {
            toml::Value::Table(t) => {
                if let (Some(kind), Some(name)) =
                    (kind_at(path), t.get("type").and_then(|v| v.as_str()))
                {
                    if !registry::is_registered(kind, name) {
                        path.push(PathSegment::Key("type".into()));
                        return Some((path.clone(), kind, name.to_string()));
                    }
                }
                for (k, v) in t {
                    path.push(PathSegment::Key(k.clone()));
                    let found = walk(v, path);
                    path.pop();
                    if found.is_some() {
                        return found;
                    }
                }
                None
            }
            toml::Value::Array(items) => {
                for (i, v) in items.iter().enumerate() {
                    path.push(PathSegment::Index(i));
                    let found = walk(v, path);
                    path.pop();
                    if found.is_some() {
                        return found;
                    }
                }
                None
            }
            _ => None,
        }
    }
    let root = toml::Value::Table(text.parse::<toml::Table>().ok()?);
    let (path, kind, name) = walk(&root, &mut Vec::new())?;
    Some(ConfigError {
        line: line_of(text, &path),
        path: FieldPath(path),
        message: format!(
            "the {kind} `{name}` is implemented but not registered: add \
             `gpstps::register!({macro_kind} <its type> as \"{name}\": \"<what it is, in one line>\");` \
             beside its `#[typetag::serde(name = \"{name}\")]` line, so that `stps list` shows it \
             and its errors name their line",
            macro_kind = kind.macro_name(),
        ),
    })
}

/// The line of the key at `path` (or of the deepest part of it that exists).
pub fn line_of(text: &str, path: &[PathSegment]) -> Option<usize> {
    let doc = toml::de::DeTable::parse(text).ok()?;
    let mut span: Option<std::ops::Range<usize>> = None;
    let mut table: Option<&toml::de::DeTable> = Some(doc.get_ref());
    let mut value: Option<&toml::de::DeValue> = None;
    for seg in path {
        match seg {
            PathSegment::Key(k) => {
                let t = match (table, value) {
                    (Some(t), _) => t,
                    (None, Some(v)) => match v.as_table() {
                        Some(t) => t,
                        None => break,
                    },
                    _ => break,
                };
                let Some((key, v)) = t.iter().find(|(key, _)| key.get_ref().as_ref() == k) else {
                    break;
                };
                span = Some(key.span());
                value = Some(v.get_ref());
                table = None;
            }
            PathSegment::Index(i) => {
                let Some(items) = value.and_then(|v| v.as_array()) else {
                    break;
                };
                let Some(item) = items.get(*i) else {
                    break;
                };
                span = Some(item.span());
                value = Some(item.get_ref());
                table = None;
            }
        }
    }
    let start = span?.start;
    Some(text[..start.min(text.len())].matches('\n').count() + 1)
}

/// The first key named `field` (a dotted path) below `path`, depth first: where a
/// validation error about `field` of the part at `path` points.
pub fn find_field(text: &str, path: &[PathSegment], field: &str) -> Vec<PathSegment> {
    let Some(root) = text.parse::<toml::Table>().ok().map(toml::Value::Table) else {
        return path.to_vec();
    };
    let Some(start) = at(&root, path) else {
        return path.to_vec();
    };
    let keys: Vec<&str> = field.split('.').collect();
    fn search(value: &toml::Value, keys: &[&str], trail: &mut Vec<PathSegment>) -> bool {
        if keys.is_empty() {
            return true;
        }
        match value {
            toml::Value::Table(t) => {
                if let Some(v) = t.get(keys[0]) {
                    trail.push(PathSegment::Key(keys[0].to_string()));
                    if search(v, &keys[1..], trail) {
                        return true;
                    }
                    trail.pop();
                }
                for (k, v) in t {
                    trail.push(PathSegment::Key(k.clone()));
                    if search(v, keys, trail) {
                        return true;
                    }
                    trail.pop();
                }
                false
            }
            toml::Value::Array(a) => {
                for (i, v) in a.iter().enumerate() {
                    trail.push(PathSegment::Index(i));
                    if search(v, keys, trail) {
                        return true;
                    }
                    trail.pop();
                }
                false
            }
            _ => false,
        }
    }
    let mut trail = Vec::new();
    if search(start, &keys, &mut trail) {
        let mut full = path.to_vec();
        full.extend(trail);
        full
    } else {
        let mut full = path.to_vec();
        full.extend(keys.iter().map(|k| PathSegment::Key(k.to_string())));
        full
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_of_nested_keys() {
        let text = "a = 1\n[env]\ntype = \"x\"\nsetting = 3\n[[methods]]\nname = \"m\"\n[methods.learner]\ntransform = { type = \"reps\", epsilon = 1 }\n";
        let p = |s: &[&str]| -> Vec<PathSegment> {
            s.iter()
                .map(|k| match k.parse::<usize>() {
                    Ok(i) => PathSegment::Index(i),
                    Err(_) => PathSegment::Key(k.to_string()),
                })
                .collect()
        };
        assert_eq!(line_of(text, &p(&["a"])), Some(1));
        assert_eq!(line_of(text, &p(&["env", "setting"])), Some(4));
        assert_eq!(
            line_of(
                text,
                &p(&["methods", "0", "learner", "transform", "epsilon"])
            ),
            Some(8)
        );
        assert_eq!(line_of(text, &p(&["methods", "0", "name"])), Some(6));
        // A missing key: its enclosing table's.
        assert_eq!(line_of(text, &p(&["env", "missing"])), Some(2));
        assert_eq!(
            find_field(text, &p(&["methods", "0"]), "epsilon"),
            p(&["methods", "0", "learner", "transform", "epsilon"])
        );
    }
}
