//! Registries: open sets of parts (loops, arbiters, cue extractors, object classes) made by
//! name, after Gymnasium's `register`/`make` and BehaviorTree.CPP's node factory.
//!
//! A registry maps a name to a constructor. A spec or a command line names a part, optionally
//! with a parameter after a colon (`fixed:avoid`); [`Registry::make`] finds the constructor
//! of the name before the colon and hands it the parameter. An unknown name is an error that
//! lists what is registered, so a typo is a one-line fix.
//!
//! ```
//! use brooks::registry::Registry;
//!
//! let mut sizes: Registry<dyn Fn() -> f64 + Send + Sync, f64> = Registry::new("size");
//! sizes
//!     .register("scaled", "the argument times the parameter", |param, factor: &f64| {
//!         let p: f64 = param.unwrap_or("1").parse().map_err(|_| "not a number".to_string())?;
//!         let v = p * factor;
//!         Ok(Box::new(move || v))
//!     })
//!     .unwrap();
//! assert_eq!(sizes.make("scaled:3", &2.0).unwrap()(), 6.0);
//! let err = sizes.make("scaledd", &2.0).err().unwrap().to_string();
//! assert_eq!(err, "unknown size `scaledd`; registered: scaled");
//! ```

use std::collections::BTreeMap;
use std::fmt;
use thiserror::Error;

/// Why a registry could not register or make a part.
#[derive(Clone, Debug, Error, PartialEq, Eq)]
pub enum RegistryError {
    #[error("unknown {kind} `{name}`; registered: {}", .known.join(", "))]
    Unknown {
        kind: &'static str,
        name: String,
        known: Vec<String>,
    },
    #[error("a {kind} called `{name}` is already registered")]
    Duplicate { kind: &'static str, name: String },
    #[error("{kind} `{name}`: {reason}")]
    Rejected {
        kind: &'static str,
        name: String,
        reason: String,
    },
}

/// A constructor: the parameter after the colon (if any) and the caller's arguments.
pub type Constructor<T, A> = Box<dyn Fn(Option<&str>, &A) -> Result<Box<T>, String> + Send + Sync>;

struct Entry<T: ?Sized, A> {
    description: String,
    make: Constructor<T, A>,
}

/// Named constructors of `T` (usually a trait object), each taking arguments `A`.
pub struct Registry<T: ?Sized, A> {
    kind: &'static str,
    entries: BTreeMap<String, Entry<T, A>>,
}

impl<T: ?Sized, A> Registry<T, A> {
    /// An empty registry; `kind` names its parts in errors (`loop`, `arbiter`, …).
    pub fn new(kind: &'static str) -> Self {
        Self {
            kind,
            entries: BTreeMap::new(),
        }
    }

    /// What the parts of this registry are called.
    pub fn kind(&self) -> &'static str {
        self.kind
    }

    /// Register a constructor. Names are unique and contain no `:` (the parameter separator).
    pub fn register(
        &mut self,
        name: &str,
        description: &str,
        make: impl Fn(Option<&str>, &A) -> Result<Box<T>, String> + Send + Sync + 'static,
    ) -> Result<(), RegistryError> {
        if name.is_empty() || name.contains(':') {
            return Err(RegistryError::Rejected {
                kind: self.kind,
                name: name.to_string(),
                reason: "a name must be non-empty and contain no `:`".into(),
            });
        }
        if self.entries.contains_key(name) {
            return Err(RegistryError::Duplicate {
                kind: self.kind,
                name: name.to_string(),
            });
        }
        self.entries.insert(
            name.to_string(),
            Entry {
                description: description.to_string(),
                make: Box::new(make),
            },
        );
        Ok(())
    }

    /// Make the part named `spec` (`name` or `name:parameter`).
    pub fn make(&self, spec: &str, args: &A) -> Result<Box<T>, RegistryError> {
        let (name, param) = match spec.split_once(':') {
            Some((n, p)) => (n, Some(p)),
            None => (spec, None),
        };
        let entry = self.entries.get(name).ok_or_else(|| RegistryError::Unknown {
            kind: self.kind,
            name: spec.to_string(),
            known: self.names().map(str::to_string).collect(),
        })?;
        (entry.make)(param, args).map_err(|reason| RegistryError::Rejected {
            kind: self.kind,
            name: spec.to_string(),
            reason,
        })
    }

    /// Whether `spec`'s name (before any colon) is registered.
    pub fn contains(&self, spec: &str) -> bool {
        self.entries.contains_key(spec.split(':').next().unwrap_or(spec))
    }

    /// The registered names, sorted.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.entries.keys().map(String::as_str)
    }

    /// (name, description), sorted by name.
    pub fn describe(&self) -> impl Iterator<Item = (&str, &str)> {
        self.entries.iter().map(|(n, e)| (n.as_str(), e.description.as_str()))
    }
}

impl<T: ?Sized, A> fmt::Debug for Registry<T, A> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Registry")
            .field("kind", &self.kind)
            .field("names", &self.entries.keys().collect::<Vec<_>>())
            .finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn registry() -> Registry<String, ()> {
        let mut r = Registry::new("greeting");
        r.register("hello", "says hello", |p, _| {
            Ok(Box::new(format!("hello {}", p.unwrap_or("you"))))
        })
        .unwrap();
        r.register("fail", "always refuses", |_, _| Err("never".into()))
            .unwrap();
        r
    }

    #[test]
    fn parts_are_made_by_name_with_an_optional_parameter() {
        let r = registry();
        assert_eq!(*r.make("hello", &()).unwrap(), "hello you");
        assert_eq!(*r.make("hello:bat", &()).unwrap(), "hello bat");
        assert!(r.contains("hello:x") && !r.contains("bye"));
        assert_eq!(r.names().collect::<Vec<_>>(), ["fail", "hello"]);
    }

    #[test]
    fn unknown_duplicate_and_refused_names_are_clear_errors() {
        let mut r = registry();
        assert_eq!(
            r.make("helo", &()).unwrap_err().to_string(),
            "unknown greeting `helo`; registered: fail, hello"
        );
        assert_eq!(
            r.register("hello", "again", |_, _| Ok(Box::new(String::new())))
                .unwrap_err()
                .to_string(),
            "a greeting called `hello` is already registered"
        );
        assert!(r.register("a:b", "", |_, _| Ok(Box::new(String::new()))).is_err());
        assert_eq!(r.make("fail", &()).unwrap_err().to_string(), "greeting `fail`: never");
    }
}
