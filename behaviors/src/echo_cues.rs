//! The bat's cue frame and the extractor that fills it each step: onset, then IID over the
//! window that starts at the onset, both from the same background-subtracted envelopes.

use crate::iid::{IidConfig, IidCue};
use crate::onset::{Background, OnsetConfig, OnsetCue, Subtracted};
use brooks::{BinauralEnvelope, Cue, CueContext, CueExtractor, CueFrame, CueKind};
use serde::{Deserialize, Serialize};

/// The cues of one step. Units in the names.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EchoCues {
    /// Index of the onset bin (0–49).
    pub onset_bin: f64,
    /// Echo-onset distance d_e. Reads 0.46 m for any range from about 0.15 to 0.5 m and
    /// nothing (3.51 m) below about 0.15 m: the emission leak masks those bins (see
    /// [`crate::onset`], "Near-range limit").
    pub onset_distance_m: f64,
    /// Interaural intensity difference; > 0 when the left ear is louder.
    pub iid_db: f64,
    /// Background-subtracted window sums, percept units.
    pub window_left: f64,
    pub window_right: f64,
    /// 1 when both windows were zero (nothing heard), else 0.
    pub silent: f64,
}

impl EchoCues {
    pub fn is_silent(&self) -> bool {
        self.silent != 0.0
    }
}

impl AsRef<EchoCues> for EchoCues {
    fn as_ref(&self) -> &EchoCues {
        self
    }
}

impl CueFrame for EchoCues {
    const NAMES: &'static [&'static str] = &[
        "onset_bin",
        "onset_distance_m",
        "iid_db",
        "window_left",
        "window_right",
        "silent",
    ];

    fn value(&self, index: usize) -> f64 {
        match index {
            0 => self.onset_bin,
            1 => self.onset_distance_m,
            2 => self.iid_db,
            3 => self.window_left,
            4 => self.window_right,
            5 => self.silent,
            _ => f64::NAN,
        }
    }

    fn kind(index: usize) -> CueKind {
        match index {
            0 => CueKind::Integer,
            5 => CueKind::Flag,
            _ => CueKind::Continuous,
        }
    }

    fn set(&mut self, index: usize, value: f64) {
        match index {
            0 => self.onset_bin = value,
            1 => self.onset_distance_m = value,
            2 => self.iid_db = value,
            3 => self.window_left = value,
            4 => self.window_right = value,
            5 => self.silent = value,
            _ => {}
        }
    }
}

/// Extracts [`EchoCues`] from a binaural envelope (≥ 50 bins per ear; bins past 50 are not
/// read). The background is the reference percept of the episode, scaled as the onset
/// config says, and is silent when the world gives no reference.
#[derive(Clone, Debug)]
pub struct EchoCueExtractor {
    pub onset: OnsetCue,
    pub iid: IidCue,
    background: Background,
    scratch: (Subtracted, crate::onset::Onset),
}

impl EchoCueExtractor {
    pub fn new(onset: OnsetConfig, iid: IidConfig) -> Self {
        Self {
            onset: OnsetCue::new(onset),
            iid: IidCue::new(iid),
            background: Background::SILENT,
            scratch: (
                Subtracted::default(),
                crate::onset::Onset {
                    bin: 49,
                    distance_m: 3.51,
                },
            ),
        }
    }

    pub fn background(&self) -> &Background {
        &self.background
    }
}

impl Default for EchoCueExtractor {
    fn default() -> Self {
        Self::new(OnsetConfig::default(), IidConfig::default())
    }
}

impl CueExtractor<BinauralEnvelope> for EchoCueExtractor {
    type Frame = EchoCues;

    fn reset(&mut self, reference: Option<&BinauralEnvelope>) {
        self.background = match reference {
            Some(r) => Background::from_reference(r, self.onset.config.background_scale),
            None => Background::SILENT,
        };
    }

    fn extract(&mut self, percept: &BinauralEnvelope, ctx: &mut CueContext<'_>, frame: &mut EchoCues) {
        self.background.subtract(percept, &mut self.scratch.0);
        let onset = self.onset.extract(&self.scratch.0, ctx.rng);
        self.scratch.1 = onset;
        let iid = self.iid.extract(&self.scratch, ctx.rng);
        *frame = EchoCues {
            onset_bin: onset.bin as f64,
            onset_distance_m: onset.distance_m,
            iid_db: iid.db,
            window_left: iid.window_left,
            window_right: iid.window_right,
            silent: if iid.silent { 1.0 } else { 0.0 },
        };
    }
}
