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
//! | [`assembly`] | [`Bat`]: the parts by name (cues, loops, arbiters, classes, arenas), the agent, the world, the training environment |
//! | [`bank`] | where echoes come from: `procedural`, `measured:DIR`, `layout:DIR` |
//! | [`experiments`] | the paper's experiments (embedded); the label traces carry is `brooks_tasks::RunLabel` |
//! | [`policy`] | the committed default SEN (embedded) and policy files |
//! | [`battery`] | many episodes of one experiment, on all cores |
//! | [`labeller`] | the reference protocols' labeller, which reads EchoVR's step info (§5.8) |
//! | [`training`] | the SEN's curriculum: schedule, environment, backend |
//! | [`training_run`] | the training driver every task's `brooks train` calls |
//! | [`task`] | [`ForagingTask`]: the bat as the `foraging` task every tool serves |
//! | [`reproduce`] | every battery of the paper, sharded and merged, beside the paper's figures |
//!
//! A battery from code:
//!
//! ```
//! use brooks_bat::{experiments, ArbiterChoice, BankSpec, Bat};
//! use brooks_worlds::outcome::ForagingRates;
//!
//! # fn main() -> Result<(), brooks_bat::BatError> {
//! let bat = Bat::reference()?; // the paper's cues, loops, arbiters, classes and arenas
//! let spec = experiments::embedded("box-maze")?;
//! let bank = BankSpec::Procedural.open(&bat.catalog.classes, 1)?;
//! let sen = ArbiterChoice::new(&bat.arbiters, Some("sen"), None)?; // the committed policy
//! let config = bat.battery_config(&spec, 4, 1); // 4 episodes, seed 1
//! let report = bat.battery(&spec, bank, &sen, &config)?;
//! let rates = report.rates();
//! assert_eq!(report.episodes.len(), 4);
//! assert!((0.0..=1.0).contains(&rates.success));
//! # Ok(())
//! # }
//! ```

pub mod assembly;
pub mod bank;
pub mod bank_cache;
pub mod battery;
mod error;
pub mod experiments;
pub mod labeller;
pub mod policy;
pub mod reproduce;
pub mod selection;
pub mod task;
pub mod training;
pub mod training_run;

pub use assembly::{ArbiterChoice, ArbiterRegistry, Bat, BatAgent, BatArbiter};
pub use bank::BankSpec;
pub use error::BatError;
pub use policy::{Policy, PolicySource};
pub use task::ForagingTask;
