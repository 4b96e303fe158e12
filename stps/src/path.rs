//! Paths into a config, as a user writes them: `methods[0].learner.transform.epsilon`.

use std::fmt;

/// One step of a path into a config.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum PathSegment {
    /// A table key.
    Key(String),
    /// An array index.
    Index(usize),
}

/// A path into a config, from its root (empty: the config as a whole).
#[derive(Clone, Debug, Default, PartialEq, Eq, Hash)]
pub struct FieldPath(pub Vec<PathSegment>);

impl FieldPath {
    /// The path of the top-level key `key`.
    pub fn key(key: &str) -> Self {
        FieldPath(vec![PathSegment::Key(key.to_string())])
    }

    /// A path written with dots and indices, as messages and [`fmt::Display`] write it
    /// (`gp.kernel.lengthscales[1]`); a key that is not an identifier cannot be written so.
    pub fn dotted(text: &str) -> Self {
        let mut out = Vec::new();
        for part in text.split('.').filter(|p| !p.is_empty()) {
            let (key, mut rest) = part.split_at(part.find('[').unwrap_or(part.len()));
            if !key.is_empty() {
                out.push(PathSegment::Key(key.to_string()));
            }
            while let Some((index, tail)) = rest.strip_prefix('[').and_then(|r| r.split_once(']')) {
                out.push(match index.parse() {
                    Ok(i) => PathSegment::Index(i),
                    Err(_) => PathSegment::Key(index.to_string()),
                });
                rest = tail;
            }
        }
        FieldPath(out)
    }

    /// This path followed by the key `key`.
    pub fn join(&self, key: &str) -> Self {
        let mut p = self.clone();
        p.0.push(PathSegment::Key(key.to_string()));
        p
    }

    /// This path followed by the index `index`.
    pub fn index(&self, index: usize) -> Self {
        let mut p = self.clone();
        p.0.push(PathSegment::Index(index));
        p
    }

    /// This path followed by `rest`.
    pub fn then(&self, rest: &FieldPath) -> Self {
        let mut p = self.clone();
        p.0.extend(rest.0.iter().cloned());
        p
    }

    /// Whether the path is empty (the config as a whole).
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// The segments.
    pub fn segments(&self) -> &[PathSegment] {
        &self.0
    }
}

impl fmt::Display for FieldPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, seg) in self.0.iter().enumerate() {
            match seg {
                PathSegment::Key(k) if i == 0 => write!(f, "{k}")?,
                PathSegment::Key(k) => write!(f, ".{k}")?,
                PathSegment::Index(n) => write!(f, "[{n}]")?,
            }
        }
        Ok(())
    }
}

impl From<Vec<PathSegment>> for FieldPath {
    fn from(segments: Vec<PathSegment>) -> Self {
        FieldPath(segments)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn segment() -> impl Strategy<Value = PathSegment> {
        prop_oneof![
            "[a-z_][a-z0-9_]{0,6}".prop_map(PathSegment::Key),
            (0usize..50).prop_map(PathSegment::Index),
        ]
    }

    proptest! {
        /// Writing a path and reading it back gives the same path (for identifier keys, and a
        /// path that starts with a key, as every config path does).
        #[test]
        fn dotted_reads_back_what_display_writes(
            first in "[a-z_][a-z0-9_]{0,6}",
            rest in proptest::collection::vec(segment(), 0..6),
        ) {
            let mut segments = vec![PathSegment::Key(first)];
            segments.extend(rest);
            let path = FieldPath(segments);
            prop_assert_eq!(FieldPath::dotted(&path.to_string()), path);
        }
    }
}
