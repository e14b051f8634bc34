//! Where the bat's echoes come from (docs/reference-model.md §11.1): `procedural`,
//! `measured:DIR` or `layout:DIR`, as commands and traces spell them.

use crate::BatError;
use brooks_worlds::classes::ClassRegistry;
use brooks_worlds::echo_bank::layout::LayoutSource;
use brooks_worlds::echo_bank::measured::MeasuredSource;
use brooks_worlds::echo_bank::procedural::{ProceduralConfig, ProceduralSource};
use brooks_worlds::echo_bank::{BankGrid, EchoBank, EchoSource};
use std::fmt;
use std::path::PathBuf;
use std::str::FromStr;
use std::sync::Arc;
use thiserror::Error;

/// A bank source as written on a command line or in a trace.
#[derive(Clone, Debug, PartialEq)]
pub enum BankSpec {
    /// The embedded generator: any distance and integer azimuth, seeded.
    Procedural,
    /// The real one-ear recordings (`pole-1m.npy`, …) extended over the grid.
    Measured(PathBuf),
    /// A folder in the authors' layout.
    Layout(PathBuf),
}

/// A bank name that is none of the three forms.
#[derive(Clone, Debug, Error, PartialEq, Eq)]
pub enum BankSpecError {
    #[error("unknown bank '{0}': expected procedural, measured:DIR or layout:DIR")]
    Unknown(String),
    #[error("bank '{given}': {kind}: needs a folder, e.g. {kind}:/data/bank")]
    NoFolder { given: String, kind: &'static str },
}

impl FromStr for BankSpec {
    type Err = BankSpecError;

    fn from_str(s: &str) -> Result<Self, BankSpecError> {
        let folder = |kind: &'static str, dir: &str| {
            if dir.is_empty() {
                Err(BankSpecError::NoFolder {
                    given: s.to_string(),
                    kind,
                })
            } else {
                Ok(PathBuf::from(dir))
            }
        };
        match s.split_once(':') {
            None if s == "procedural" => Ok(BankSpec::Procedural),
            Some(("measured", dir)) => folder("measured", dir).map(BankSpec::Measured),
            Some(("layout", dir)) => folder("layout", dir).map(BankSpec::Layout),
            _ => Err(BankSpecError::Unknown(s.to_string())),
        }
    }
}

impl fmt::Display for BankSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BankSpec::Procedural => f.write_str("procedural"),
            BankSpec::Measured(dir) => write!(f, "measured:{}", dir.display()),
            BankSpec::Layout(dir) => write!(f, "layout:{}", dir.display()),
        }
    }
}

impl BankSpec {
    /// The source of recordings of `classes`; `procedural` is built from `config` (seed and
    /// repeats).
    pub fn source(&self, classes: &ClassRegistry, config: ProceduralConfig) -> Result<Box<dyn EchoSource>, BatError> {
        let failed = |source| BatError::Bank {
            bank: self.to_string(),
            source,
        };
        Ok(match self {
            BankSpec::Procedural => Box::new(ProceduralSource::new(config)),
            BankSpec::Measured(dir) => Box::new(MeasuredSource::open(dir, classes).map_err(failed)?),
            BankSpec::Layout(dir) => Box::new(LayoutSource::open(dir, classes, BankGrid::reference()).map_err(failed)?),
        })
    }

    /// The bank of `classes` with its lazy cache, ready for synthesis; `seed` seeds the
    /// procedural source.
    ///
    /// The procedural bank is shared: within a process while one is alive, and across
    /// processes through the disk cache of [`crate::bank_cache`] (results are the same bits).
    pub fn open(&self, classes: &Arc<ClassRegistry>, seed: u64) -> Result<Arc<EchoBank>, BatError> {
        let config = ProceduralConfig {
            seed,
            ..ProceduralConfig::default()
        };
        let source = self.source(classes, config.clone())?;
        if *self != BankSpec::Procedural {
            return Ok(Arc::new(EchoBank::new(classes.clone(), source)));
        }
        let key = crate::bank_cache::key(&config, classes, source.grid());
        Ok(crate::bank_cache::shared(&key, || {
            EchoBank::new(classes.clone(), source)
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bank_specs_parse_and_print() {
        assert_eq!("procedural".parse::<BankSpec>(), Ok(BankSpec::Procedural));
        assert_eq!(
            "measured:/data/echoes".parse::<BankSpec>(),
            Ok(BankSpec::Measured("/data/echoes".into()))
        );
        assert_eq!("layout:bank".parse::<BankSpec>(), Ok(BankSpec::Layout("bank".into())));
        // Only the first ':' separates: Windows drives and odd folder names survive.
        assert_eq!(
            "layout:C:\\bank".parse::<BankSpec>(),
            Ok(BankSpec::Layout("C:\\bank".into()))
        );
        for spec in ["procedural", "measured:/a/b", "layout:x"] {
            assert_eq!(spec.parse::<BankSpec>().map(|b| b.to_string()), Ok(spec.to_string()));
        }
    }

    #[test]
    fn bad_bank_specs_are_refused_with_the_expected_forms() {
        for bad in [
            "",
            "proc",
            "Procedural",
            "procedural:",
            "procedural:x",
            "measured",
            "layout",
            "disk:/x",
        ] {
            let err = bad.parse::<BankSpec>().unwrap_err().to_string();
            assert!(err.contains("procedural, measured:DIR or layout:DIR"), "{bad}: {err}");
        }
        for bad in ["measured:", "layout:"] {
            let err = bad.parse::<BankSpec>().unwrap_err().to_string();
            assert!(err.contains("needs a folder"), "{bad}: {err}");
        }
    }
}
