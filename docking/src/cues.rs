//! The docking bat's cues: the foraging bat's echo-onset distance and IID, from the
//! envelope, and how flower-like the first echo's spectrum is.
//!
//! **Flower-likeness** is the Pearson correlation of the echo's log power spectrum with the
//! flower's, learned once from the flower's own echoes: one template per recording distance,
//! straight ahead and square to the opening, because the floor's copy of every echo follows
//! it by a delay that depends on range and colours every class's spectrum alike. The echo is
//! compared with the two templates whose onsets lie nearest to its own, and the better match
//! counts; a negative correlation scores 0, silence scores 0. A correlation does not change
//! when the recording is scaled.
//!
//! **Over calls**: the flower's pattern is the same from call to call; the foliage's changes
//! with every call, as the leaves' interference does with angle and repeat. The frame's
//! `flower_score` is therefore the lowest of the last [`CALLS`] calls' scores: a plant must
//! look like a flower three times running to pass for one (`flower_score_now` is this call's).
//!
//! **Range to the flower**: `flower_range_m` is the echo-onset distance of the last call that
//! was flower-like ([`FLOWER_LIKE`]) and heard beyond [`RELIABLE_RANGE_M`], less the distance
//! the body has flown since (the efference copy): inside half a metre the emission leak masks
//! the onset (docs/reference-model.md, "near-range limit") and hides the flower's spectrum,
//! so the bat docks on dead reckoning. It is infinite before a fix, once the body has flown
//! [`FORGET_PAST_M`] past it, and when a call from beyond the mask contradicts it (the flower
//! should be heard there, and this call's echo is not flower-like: the fix was foliage).

use crate::ear::DockingPercept;
use crate::flower::FLOWER;
use crate::spectrum::{OnsetSpectrum, SpectralStage};
use brooks::{CueContext, CueExtractor, CueFrame, CueKind};
use brooks_behaviors::{EchoCueExtractor, EchoCues};
use brooks_worlds::classes::ClassRegistry;
use brooks_worlds::echo_bank::procedural::{ProceduralConfig, ProceduralSource};
use brooks_worlds::echo_bank::CellId;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Power below this fraction of the band's peak counts as this fraction (−30 dB): the
/// log spectrum's deepest notches are not measured below the noise.
const LOG_FLOOR: f64 = 1e-3;

/// The spectrum in dB re its peak, floored, with its mean removed and scaled to unit norm:
/// the correlation of two such shapes is their dot product. `false` (and `out` unusable) for
/// silence or a flat spectrum.
fn shape(power: &[f64], out: &mut Vec<f64>) -> bool {
    out.clear();
    let peak = power.iter().copied().filter(|p| p.is_finite()).fold(0.0f64, f64::max);
    if peak <= 0.0 || power.is_empty() {
        return false;
    }
    out.extend(power.iter().map(|p| {
        let r = if p.is_finite() { p / peak } else { 0.0 };
        10.0 * r.max(LOG_FLOOR).log10()
    }));
    let mean = out.iter().sum::<f64>() / out.len() as f64;
    out.iter_mut().for_each(|v| *v -= mean);
    let norm = out.iter().map(|v| v * v).sum::<f64>().sqrt();
    if !(norm > 0.0 && norm.is_finite()) {
        return false;
    }
    out.iter_mut().for_each(|v| *v /= norm);
    true
}

/// The seed of the generator the flower's templates are learned from.
pub const TEMPLATE_SEED: u64 = 1001;

/// The calls over which the flower evidence is the lowest score.
pub const CALLS: usize = 3;
/// A call is flower-like at this score (over [`CALLS`] calls).
pub const FLOWER_LIKE: f64 = 0.95;
/// Onset distances beyond this are trusted as fixes, m.
pub const RELIABLE_RANGE_M: f64 = 0.5;
/// A fix is forgotten once the body has flown this far past it, m.
pub const FORGET_PAST_M: f64 = 0.3;

/// The flower's spectra as the bat has learned them: (onset sample, shape) per distance.
#[derive(Clone, Debug, PartialEq)]
pub struct FlowerTemplates {
    templates: Vec<(usize, Vec<f64>)>,
}

impl FlowerTemplates {
    /// Learn the templates from the flower class of `classes`, as the procedural generator
    /// renders it with a seed of its own ([`TEMPLATE_SEED`], not the batteries' banks: the
    /// flower the bat learned on is not the one it flies to), the first repeat, straight
    /// ahead and square to its opening, through `stage`.
    pub fn learn(classes: &ClassRegistry, stage: &mut SpectralStage) -> Result<Self, String> {
        let id = classes.resolve(FLOWER).map_err(|e| e.to_string())?;
        let class = classes.class(id);
        let source = ProceduralSource::new(ProceduralConfig {
            seed: TEMPLATE_SEED,
            ..ProceduralConfig::default()
        });
        let mut spectrum = OnsetSpectrum::default();
        let mut templates = Vec::new();
        for &distance_m in &class.distances_m {
            let cell = CellId {
                class: id,
                distance_m,
                azimuth_deg: 0,
                aspect_deg: 0,
            };
            let left = source.recording(class, cell, 0, true);
            let right = source.recording(class, cell, 0, false);
            stage.analyse(&left, &right, &mut spectrum);
            let mut s = Vec::new();
            if let (Some(onset), true) = (spectrum.onset_sample, shape(&spectrum.power, &mut s)) {
                templates.push((onset, s));
            }
        }
        if templates.is_empty() {
            return Err("the flower's echo is never heard: no template to learn".into());
        }
        templates.sort_by_key(|t| t.0);
        Ok(Self { templates })
    }

    /// How flower-like `spectrum` is, in [0, 1]; `scratch` holds its shape.
    pub fn score(&self, spectrum: &OnsetSpectrum, scratch: &mut Vec<f64>) -> f64 {
        let Some(onset) = spectrum.onset_sample else {
            return 0.0;
        };
        if !shape(&spectrum.power, scratch) {
            return 0.0;
        }
        // The first template at or after the onset, and the one before it.
        let after = self.templates.partition_point(|t| t.0 < onset);
        let nearest = [after.checked_sub(1), Some(after)];
        let best = nearest
            .iter()
            .flatten()
            .filter_map(|&i| self.templates.get(i))
            .filter(|t| t.1.len() == scratch.len())
            .map(|t| t.1.iter().zip(scratch.iter()).map(|(a, b)| a * b).sum::<f64>())
            .fold(0.0f64, f64::max);
        if best.is_finite() {
            best.clamp(0.0, 1.0)
        } else {
            0.0
        }
    }
}

/// The cues of one call. Units in the names.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DockingCues {
    /// The foraging bat's cues, from the envelope.
    #[serde(flatten)]
    pub echo: EchoCues,
    /// How flower-like the first echo's spectrum was over the last [`CALLS`] calls (the
    /// lowest of their scores), [0, 1].
    pub flower_score: f64,
    /// How flower-like this call's first echo is, [0, 1].
    pub flower_score_now: f64,
    /// The range to the flower last heard, dead-reckoned since, m (infinite: none).
    pub flower_range_m: f64,
    /// 1 when the spectral stage heard no echo past the emission leak.
    pub spectrum_silent: f64,
}

impl AsRef<EchoCues> for DockingCues {
    fn as_ref(&self) -> &EchoCues {
        &self.echo
    }
}

impl CueFrame for DockingCues {
    const NAMES: &'static [&'static str] = &[
        "onset_bin",
        "onset_distance_m",
        "iid_db",
        "window_left",
        "window_right",
        "silent",
        "flower_score",
        "flower_score_now",
        "flower_range_m",
        "spectrum_silent",
    ];

    fn value(&self, index: usize) -> f64 {
        match index {
            0..=5 => self.echo.value(index),
            6 => self.flower_score,
            7 => self.flower_score_now,
            8 => self.flower_range_m,
            9 => self.spectrum_silent,
            _ => f64::NAN,
        }
    }

    fn set(&mut self, index: usize, value: f64) {
        match index {
            0..=5 => self.echo.set(index, value),
            6 => self.flower_score = value,
            7 => self.flower_score_now = value,
            8 => self.flower_range_m = value,
            9 => self.spectrum_silent = value,
            _ => {}
        }
    }

    fn kind(index: usize) -> CueKind {
        match index {
            0..=5 => EchoCues::kind(index),
            9 => CueKind::Flag,
            _ => CueKind::Continuous,
        }
    }
}

/// Fills [`DockingCues`]: the foraging bat's extractor on the envelope, the templates on the
/// spectrum.
#[derive(Clone, Debug)]
pub struct DockingCueExtractor {
    echo: EchoCueExtractor,
    templates: Arc<FlowerTemplates>,
    scratch: Vec<f64>,
    /// The last calls' scores, a ring (0 before the episode's first calls).
    recent: [f64; CALLS],
    call: usize,
    /// The last fix on the flower, m, and the distance flown since.
    fix_m: Option<f64>,
    flown_m: f64,
}

impl DockingCueExtractor {
    pub fn new(templates: Arc<FlowerTemplates>) -> Self {
        Self {
            echo: EchoCueExtractor::default(),
            templates,
            scratch: Vec::with_capacity(64),
            recent: [0.0; CALLS],
            call: 0,
            fix_m: None,
            flown_m: 0.0,
        }
    }
}

impl DockingCueExtractor {
    /// Dead reckoning from the last fix (see the module's doc).
    fn flower_range(&mut self, frame: &DockingCues, ctx: &CueContext<'_>) -> f64 {
        if let Some(c) = ctx.executed {
            if c.linear_m_s.is_finite() {
                self.flown_m += c.linear_m_s.max(0.0) * ctx.dt_s;
            }
        }
        let d = frame.echo.onset_distance_m;
        if frame.flower_score >= FLOWER_LIKE && !frame.echo.is_silent() && d.is_finite() && d > RELIABLE_RANGE_M {
            self.fix_m = Some(d);
            self.flown_m = 0.0;
        }
        // A fix the bat should still hear past the leak's mask, but does not: it was foliage
        // that looked like a flower for a few calls. Forget it.
        let contradicted = |range: f64| range > RELIABLE_RANGE_M + 0.05 && frame.flower_score_now < FLOWER_LIKE - 0.1;
        match self.fix_m {
            Some(fix) if fix - self.flown_m > -FORGET_PAST_M && !contradicted(fix - self.flown_m) => fix - self.flown_m,
            _ => {
                self.fix_m = None;
                f64::INFINITY
            }
        }
    }
}

impl CueExtractor<DockingPercept> for DockingCueExtractor {
    type Frame = DockingCues;

    fn reset(&mut self, reference: Option<&DockingPercept>) {
        self.echo.reset(reference.map(|r| &r.envelope));
        self.recent = [0.0; CALLS];
        self.call = 0;
        self.fix_m = None;
        self.flown_m = 0.0;
    }

    fn extract(&mut self, percept: &DockingPercept, ctx: &mut CueContext<'_>, frame: &mut DockingCues) {
        self.echo.extract(&percept.envelope, ctx, &mut frame.echo);
        let now = self.templates.score(&percept.spectrum, &mut self.scratch);
        self.recent[self.call % CALLS] = now;
        self.call = self.call.wrapping_add(1);
        frame.flower_score_now = now;
        frame.flower_score = self.recent.iter().copied().fold(1.0, f64::min);
        frame.flower_range_m = self.flower_range(frame, ctx);
        frame.spectrum_silent = if percept.spectrum.is_silent() { 1.0 } else { 0.0 };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fix is kept, negative, down to the distance past it at which it is forgotten, so
    /// that the dock loop's failure (flown past by less than that) can fire.
    #[test]
    fn a_fix_goes_negative_before_it_is_forgotten_and_the_dock_loop_fails_on_it() {
        use crate::dock::Dock;
        use brooks::{Behavior, BehaviorContext, LoopEnding, LoopStatus, MotorCommand, SeedTree};
        let mut x = DockingCueExtractor::new(Arc::new(FlowerTemplates { templates: Vec::new() }));
        let mut rng = SeedTree::new(1).rng();
        // The last flower-like call, just beyond the leak's mask.
        let mut frame = DockingCues {
            flower_score: 1.0,
            flower_score_now: 1.0,
            ..DockingCues::default()
        };
        frame.echo.onset_distance_m = 0.52;
        let ctx = CueContext {
            step: 0,
            dt_s: 0.02,
            executed: None,
            rng: &mut rng,
        };
        assert_eq!(x.flower_range(&frame, &ctx), 0.52);
        // Then silence (the leak's mask), flying at 1 m/s: 2 cm per call.
        frame.flower_score = 0.0;
        frame.flower_score_now = 0.0;
        frame.echo = EchoCues {
            silent: 1.0,
            onset_distance_m: 3.51,
            ..EchoCues::default()
        };
        let (mut dock, mut failed, mut lowest) = (Dock::default(), false, f64::INFINITY);
        let mut loop_rng = SeedTree::new(2).rng();
        for step in 1..100 {
            let executed = Some(MotorCommand::new(1.0, 0.0));
            let ctx = CueContext {
                step,
                dt_s: 0.02,
                executed,
                rng: &mut rng,
            };
            frame.flower_range_m = x.flower_range(&frame, &ctx);
            if frame.flower_range_m.is_finite() {
                lowest = lowest.min(frame.flower_range_m);
            }
            let mut bctx = BehaviorContext::new(step, 0.02, LoopStatus::Active, executed, &mut loop_rng);
            dock.propose(&frame, &mut bctx);
            failed |= bctx.ending() == Some(LoopEnding::Failed);
        }
        assert!(lowest < -dock.config.overshoot_m && lowest > -FORGET_PAST_M, "{lowest}");
        assert!(failed, "the dock loop fails once flown past");
        assert!(frame.flower_range_m.is_infinite(), "and the fix is forgotten");
    }

    #[test]
    fn a_shape_is_unit_norm_and_zero_mean_and_silence_has_none() {
        let mut s = Vec::new();
        assert!(shape(&[1.0, 4.0, 2.0, 0.0], &mut s));
        assert!((s.iter().map(|v| v * v).sum::<f64>() - 1.0).abs() < 1e-12);
        assert!(s.iter().sum::<f64>().abs() < 1e-12);
        assert!(!shape(&[0.0; 4], &mut s));
        assert!(!shape(&[3.0; 4], &mut s), "a flat spectrum has no shape");
        assert!(!shape(&[], &mut s));
    }
}
