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
//! | [`dock`] | the docking loop: its turn law, velocity profile and endings |
//! | [`labeller`] | the outcomes: docked, collision, wrong side, lost, timeout |
//! | [`shadow`] | how often arbiters would have chosen otherwise on the same steps |
//! | [`assembly`] | [`NectarBat`]: the parts by name, the agent, the world, batteries |
//!
//! The experiments are `docking/specs/*.toml`, embedded by [`experiments`].

pub mod assembly;
pub mod cues;
pub mod dock;
pub mod ear;
mod error;
pub mod experiments;
pub mod flower;
pub mod labeller;
pub mod shadow;
pub mod spectrum;

pub use assembly::{ArbiterChoice, NectarBat};
pub use error::DockingError;
