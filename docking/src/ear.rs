//! The docking bat's ear: the reference cochlea (its envelope, for the echo-onset and IID
//! cues) beside the spectral stage (the first echo's spectrum, for the flower cue), both fed
//! the same recording each call.

use crate::spectrum::{OnsetSpectrum, SpectralStage};
use brooks::{BatchSensor, BinauralEnvelope, Features, Sensor};
use brooks_worlds::cochlea::Cochlea;
use brooks_worlds::waveform::BinauralWaveform;
use serde::{Deserialize, Serialize};
use smallvec::SmallVec;

/// What the ear hears in one call.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DockingPercept {
    /// The cochlea's envelope, as the foraging bat hears it.
    pub envelope: BinauralEnvelope,
    /// The first echo's spectrum.
    pub spectrum: OnsetSpectrum,
}

/// The spectrum's features span this many dB below its peak (mapped to [0, 1]).
const FEATURE_RANGE_DB: f64 = 30.0;

/// A learned arbiter reads the envelope (left, then right, as the foraging SEN) and then the
/// spectrum's shape: each band bin in dB re the band's peak, mapped from −30…0 dB to 0…1
/// (all zeros when nothing was heard), so that its inputs do not depend on the echo's level.
impl Features for DockingPercept {
    fn feature_len(&self) -> usize {
        self.envelope.feature_len() + self.spectrum.power.len()
    }

    fn write_features(&self, out: &mut [f32]) {
        let (envelope, spectrum) = out.split_at_mut(self.envelope.feature_len());
        self.envelope.write_features(envelope);
        let peak = self.spectrum.power.iter().copied().fold(0.0f64, f64::max);
        for (o, p) in spectrum.iter_mut().zip(&self.spectrum.power) {
            *o = if peak > 0.0 && p.is_finite() {
                let db = 10.0 * (p / peak).max(1e-12).log10();
                (1.0 + db / FEATURE_RANGE_DB).clamp(0.0, 1.0) as f32
            } else {
                0.0
            };
        }
    }
}

/// The ear: the cochlea and the spectral stage.
#[derive(Clone, Debug, Default)]
pub struct DockingEar {
    pub cochlea: Cochlea,
    pub spectral: SpectralStage,
}

impl DockingEar {
    /// The spectral stage on the samples the ear reads.
    fn analyse(&mut self, stimulus: &BinauralWaveform, spectrum: &mut OnsetSpectrum) {
        let n = self.samples_read();
        let (left, right) = (
            &stimulus.left[..n.min(stimulus.left.len())],
            &stimulus.right[..n.min(stimulus.right.len())],
        );
        self.spectral.analyse(left, right, spectrum);
    }

    /// The samples of a recording this ear reads: the cochlea's (the spectral window of the
    /// last echo it can hear ends inside them).
    pub fn samples_read(&self) -> usize {
        self.cochlea.samples_read()
    }
}

impl Sensor for DockingEar {
    type Stimulus = BinauralWaveform;
    type Percept = DockingPercept;

    fn blank_percept(&self) -> DockingPercept {
        DockingPercept {
            envelope: self.cochlea.blank_percept(),
            spectrum: OnsetSpectrum {
                onset_sample: None,
                power: vec![0.0; self.spectral.band_len()],
            },
        }
    }

    fn sense(&mut self, stimulus: &BinauralWaveform, percept: &mut DockingPercept) {
        self.cochlea.sense(stimulus, &mut percept.envelope);
        self.analyse(stimulus, &mut percept.spectrum);
    }

    fn reset(&mut self) {
        self.cochlea.reset();
    }
}

/// Many recordings at once: the cochlea senses them in its SIMD lanes, then the spectral
/// stage analyses each in turn. Neither keeps anything from call to call but its working
/// buffers, so one ear serves a whole batch, with the percepts of one call per recording.
impl BatchSensor for DockingEar {
    fn batch_width(&self) -> usize {
        self.cochlea.batch_width()
    }

    fn sense_batch(&mut self, stimuli: &[&BinauralWaveform], percepts: &mut [&mut DockingPercept]) {
        // Groups of at most `GROUP`, so that the list of envelopes lives on the stack.
        const GROUP: usize = 8;
        for (stimuli, percepts) in stimuli.chunks(GROUP).zip(percepts.chunks_mut(GROUP)) {
            let mut envelopes: SmallVec<[&mut BinauralEnvelope; GROUP]> =
                percepts.iter_mut().map(|p| &mut p.envelope).collect();
            self.cochlea.sense_batch(stimuli, &mut envelopes);
            drop(envelopes);
            for (stimulus, percept) in stimuli.iter().zip(percepts.iter_mut()) {
                self.analyse(stimulus, &mut percept.spectrum);
            }
        }
    }
}
