//! What the worlds tests share: the reference model's classes and arenas (the bat crate
//! registers the same ones), the procedural bank, the specs of `specs/experiments`.
#![allow(dead_code)]

use brooks_worlds::arena::{ArenaRegistry, ArenaSpec};
use brooks_worlds::classes::{reference, ClassId, ClassRegistry};
use brooks_worlds::echo_bank::procedural::{ProceduralConfig, ProceduralSource};
use brooks_worlds::echo_bank::EchoBank;
use brooks_worlds::echo_vr::EchoVr;
use brooks_worlds::experiment::{Catalog, ExperimentSpec};
use std::path::PathBuf;
use std::sync::{Arc, OnceLock};

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The pole (class 1), the plant (class 2), the box and the donut.
pub fn catalog() -> Catalog {
    let mut classes = ClassRegistry::new();
    classes.register(reference::pole()).unwrap();
    classes.register(reference::plant()).unwrap();
    let mut arenas = ArenaRegistry::default();
    for name in ["box", "donut"] {
        let path = root().join(format!("specs/arenas/{name}.toml"));
        let spec: ArenaSpec = brooks::spec::load(&path).unwrap_or_else(|e| panic!("{e}"));
        arenas.register(name, spec).unwrap();
    }
    Catalog {
        classes: Arc::new(classes),
        arenas,
    }
}

pub const POLE: ClassId = ClassId(1);
pub const PLANT: ClassId = ClassId(2);

/// One procedural bank per test binary (cells are built lazily and shared).
pub fn bank() -> Arc<EchoBank> {
    static BANK: OnceLock<Arc<EchoBank>> = OnceLock::new();
    BANK.get_or_init(|| {
        Arc::new(EchoBank::new(
            catalog().classes,
            Box::new(ProceduralSource::new(ProceduralConfig::default())),
        ))
    })
    .clone()
}

/// A fresh procedural bank over `classes` (a test's own registry).
pub fn bank_of(classes: Arc<ClassRegistry>) -> Arc<EchoBank> {
    Arc::new(EchoBank::new(
        classes,
        Box::new(ProceduralSource::new(ProceduralConfig::default())),
    ))
}

/// A synthesiser with the default settings on a fresh procedural bank over `classes`.
pub fn synth_of(classes: Arc<ClassRegistry>) -> brooks_worlds::synthesis::EchoSynth {
    brooks_worlds::synthesis::EchoSynth::new(bank_of(classes), brooks_worlds::synthesis::SynthConfig::default())
}

/// `specs/experiments/<name>.toml`.
pub fn spec(name: &str) -> ExperimentSpec {
    ExperimentSpec::load(&root().join(format!("specs/experiments/{name}.toml"))).unwrap_or_else(|e| panic!("{e}"))
}

/// EchoVR for an experiment, on the shared bank.
pub fn echo_vr(spec: &ExperimentSpec) -> EchoVr {
    let world = spec.world(&catalog()).unwrap_or_else(|e| panic!("{e}"));
    EchoVr::new(spec, &world, bank())
}
