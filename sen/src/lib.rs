//! The strategy-selection network (SEN) of the reference model (docs/reference-model.md §6): a DQN
//! that picks, every step, which loop drives — as an [`Arbiter`] like any other — and its
//! trainer.
//!
//! - [`network`]: the architecture, weights and initialisation; the [`network::Backend`] trait;
//! - [`native`]: the hand-written backend (both cores); `dfdx_backend` (feature `dfdx`) the
//!   dfdx 0.13 one, held to the same numbers by a test;
//! - [`replay`], [`train`], [`checkpoint`], [`config`]: the faithful trainer and its options;
//! - [`policy`]: the self-describing policy file.

pub mod checkpoint;
pub mod config;
#[cfg(feature = "dfdx")]
pub mod dfdx_backend;
pub mod native;
pub mod network;
pub mod policy;
pub mod replay;
pub mod train;

pub mod arbiter;
pub use arbiter::Sen;
