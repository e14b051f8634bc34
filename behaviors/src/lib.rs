//! Sensorimotor loops and the cues they read, for the echolocating bat of Nguyen &
//! Vanderelst (SSCI 2022), docs/reference-model.md §3–§4, `faithful` profile.
//!
//! - [`onset`]: echo-onset distance d_e, the first loud bin after background subtraction;
//! - [`iid`]: interaural intensity difference over a 10-bin window from the onset;
//! - [`echo_cues`]: both, composed into the [`EchoCues`] frame an agent extracts each step;
//! - [`avoid`] and [`approach`]: the two loops, with the paper's velocity profiles (Fig. 3)
//!   and the code's turn laws, written in the code's per-step units and converted to SI once.
//!
//! Sign convention (§11.6): positive azimuth, positive ω and positive IID all mean LEFT.

pub mod approach;
pub mod avoid;
pub mod echo_cues;
pub mod iid;
pub mod onset;

pub use approach::Approach;
pub use avoid::Avoid;
pub use echo_cues::{EchoCueExtractor, EchoCues};
pub use iid::{IidConfig, IidCue};
pub use onset::{OnsetConfig, OnsetCue, ONSET_DISTANCE_TABLE_M};

/// The call rate of the bat, 50 Hz (paper §II; code `freq_call = 50`): one step is 20 ms.
pub const CALL_RATE_HZ: f64 = 50.0;
