//! Worlds for Brooks agents.
//!
//! EchoVR, the simulated world of the reference bat (docs/reference-model.md §1, §2, §5):
//! - [`echo_bank`]: reference echoes on the §1.2 grid from three sources (procedural,
//!   measured, the authors' folder layout), cached lazily;
//! - [`synthesis`]: the echo of one call at a pose (§1.3–§1.5);
//! - [`filters`], [`gammatone`], [`cochlea`]: the cochlear model (§2), a `Sensor`;
//! - [`classes`]: object classes by name (the reference pole and plant in
//!   [`classes::reference`]);
//! - [`arena`], [`task`], [`experiment`]: arenas as data, targets, contacts, levels and
//!   experiment specs (§5);
//! - [`echo_vr`]: the world as a Gymnasium-shaped environment (§5.5–§5.7);
//! - [`outcome`]: the labels of the test protocols and their labeller (§5.8);
//! - [`waveform`], [`npy`]: the recording and its file format;
//!
//! and [`toy`]: a geometric echo world with no acoustics, for fast framework tests.

pub mod arena;
pub mod classes;
pub mod cochlea;
pub mod compress;
pub mod echo_bank;
pub mod echo_vr;
pub mod experiment;
pub mod filters;
pub mod gammatone;
pub mod noise;
pub mod npy;
pub mod outcome;
pub mod synthesis;
pub mod task;
pub mod toy;
pub mod waveform;

/// A fingerprint of this crate's source as built (see `build.rs`): caches of what the code
/// computes (echo-bank snapshots) carry it, and are rebuilt when it differs.
pub const SOURCE_FINGERPRINT: &str = env!("BROOKS_WORLDS_SOURCE_FINGERPRINT");
