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
/// The avoid and approach laws are written per step at this rate (docs/reference-model.md
/// §4), so these loops run at this rate only.
pub const CALL_RATE_HZ: f64 = 50.0;

/// The loops' step check: the experiment's step must be the one their per-step laws were
/// written for (an assembly at another call rate is refused, rather than flying the laws at
/// another speed).
pub fn check_call_rate(dt_s: f64) -> Result<(), String> {
    if (dt_s * CALL_RATE_HZ - 1.0).abs() < 1e-9 {
        Ok(())
    } else {
        Err(format!(
            "its laws are written per step at the paper's {CALL_RATE_HZ} Hz call rate (steps of {} s)",
            1.0 / CALL_RATE_HZ
        ))
    }
}
