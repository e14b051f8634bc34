//! # brooks-bat: the reference bat as a library
//!
//! The echolocating bat of Nguyen & Vanderelst, "Toward Behavior-Based models of bat
//! echolocation" (IEEE SSCI 2022), assembled from the Brooks crates: EchoVR as its world
//! (`brooks-worlds`), the cochlea as its sensor, the echo-onset and IID cues and the avoid
//! and approach loops (`brooks-behaviors`), and an arbiter chosen by name — the learned SEN
//! (`brooks-sen`) or a classic one (`brooks-arbiters`). `docs/reference-model.md` in the
//! repository says what each part follows.
//!
//! | module | holds |
//! | --- | --- |
//! | [`assembly`] | the agent, the world, the training environment, the arbiters by name |
//! | [`bank`] | where echoes come from: `procedural`, `measured:DIR`, `layout:DIR` |
//! | [`experiments`] | the paper's experiments (embedded) and the label traces carry |
//! | [`policy`] | the committed default SEN (embedded) and policy files |
//! | [`battery`] | many episodes of one experiment, on all cores |
//! | [`training`] | the SEN's curriculum: schedule, environment, backend |
//! | [`reproduce`] | every battery of the paper, sharded and merged, beside the paper's figures |
//!
//! A battery from code:
//!
//! ```
//! use brooks_bat::{assembly, battery, experiments, BankSpec};
//! use brooks_worlds::battery::BatteryConfig;
//!
//! # fn main() -> Result<(), brooks_bat::BatError> {
//! let spec = experiments::embedded("box-maze")?;
//! let bank = BankSpec::Procedural.open(1)?;
//! let arbiters = assembly::arbiters();
//! let sen = assembly::ArbiterChoice::new(&arbiters, Some("sen"), None)?; // the committed policy
//! let report = battery::run(&spec, bank, &arbiters, &sen, &BatteryConfig::new(4, 1))?;
//! let rates = report.rates();
//! assert_eq!(report.episodes.len(), 4);
//! assert!((0.0..=1.0).contains(&rates.success));
//! # Ok(())
//! # }
//! ```

pub mod assembly;
pub mod bank;
pub mod battery;
mod error;
pub mod experiments;
pub mod policy;
pub mod reproduce;
pub mod training;

pub use assembly::{ArbiterChoice, ArbiterRegistry, BatAgent, BatArbiter};
pub use bank::BankSpec;
pub use error::BatError;
pub use policy::{Policy, PolicySource};
