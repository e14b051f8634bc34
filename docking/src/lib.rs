//! # brooks-docking: nectar docking, a second task built on Brooks from outside
//!
//! A nectar-feeding bat finds a bat-pollinated flower by echolocation, slows down and docks
//! at its corolla. This crate is that task, written on the public API of the Brooks crates
//! like any user's: nothing in them knows of flowers.
//!
//! | module | holds |
//! | --- | --- |
//! | [`flower`] | the `flower` object class: an oriented beacon with a fixed spectral ripple |
//! | [`spectrum`] | the spectral stage: the first echo's power spectrum (rustfft) |
//! | [`ear`] | the ear: the reference cochlea beside the spectral stage |
//! | [`cues`] | the cue frame and the flower-likeness score, from learned templates |
//! | [`search`] | the search loop: fly on, turn toward a flower-like echo, cast in circles after a second without one |
//! | [`dock`] | the docking loop: its turn law, velocity profile and endings |
//! | [`labeller`] | the outcomes: docked, collision, wrong side, lost, timeout |
//! | [`training`] | the three-loop SEN's training environment (the trainer of `brooks-sen`) |
//! | [`assembly`] | [`NectarBat`]: the parts by name, the agent, the world, batteries |
//! | [`task`] | [`DockingTask`]: nectar docking as the `docking` task every tool serves |
//!
//! The experiments are `docking/specs/*.toml`, embedded by [`experiments`].
//!
//! A battery from code:
//!
//! ```
//! use brooks_bat::BankSpec;
//! use brooks_docking::labeller::LABELS;
//! use brooks_docking::{experiments, NectarBat};
//!
//! # fn main() -> Result<(), brooks_docking::DockingError> {
//! let nectar = NectarBat::new()?; // the reference classes and the flower, three loops, the arbiters
//! let spec = experiments::embedded("two-flowers")?;
//! let bank = BankSpec::Procedural.open(&nectar.catalog.classes, 1)?;
//! let utility = nectar.choose("utility", None)?;
//! let report = nectar.battery(&spec, bank, &utility, &nectar.battery_config(&spec, 2, 1))?;
//! let labels: Vec<String> = LABELS.map(String::from).into();
//! let total: f64 = report.label_rates(&labels).iter().map(|(_, rate)| rate).sum();
//! assert_eq!(report.episodes.len(), 2);
//! assert!((total - 1.0).abs() < 1e-12);
//! # Ok(())
//! # }
//! ```

pub mod assembly;
pub mod cues;
pub mod dock;
pub mod ear;
mod error;
pub mod experiments;
pub mod flower;
pub mod labeller;
pub mod search;
pub mod spectrum;
pub mod task;
pub mod training;

pub use assembly::{ArbiterChoice, NectarBat};
pub use error::DockingError;
pub use task::DockingTask;
