//! Worlds for Brooks agents.
//!
//! EchoVR, the simulated world of the reference bat (REFERENCE_MODEL §1, §2, §5):
//! - [`waveform`]: the binaural recording and its time/range axis;
//! - [`npy`]: the `.npy` format of echo recordings;
//! - [`filters`], [`gammatone`], [`cochlea`]: the cochlear model, a `Sensor`;
//!
//! and [`toy`]: a geometric echo world with no acoustics, for fast framework tests.

pub mod cochlea;
pub mod echo_bank;
pub mod filters;
pub mod gammatone;
pub mod npy;
pub mod synthesis;
pub mod toy;
pub mod waveform;
