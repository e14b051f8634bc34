//! The embedded default bank: a physically based echo generator (docs/reference-model.md §11.1).
//!
//! Each recording is what one microphone of the sonar head records for one call:
//!
//! - the **emission leak**, the 40 kHz pulse picked up directly, at the start of every
//!   recording (onset sample 60, peak ≈ 1070 at sample 150);
//! - static **room clutter**: a few weak reflections at fixed ranges, the same in every
//!   recording (so that background subtraction removes them, as with the real bank);
//! - coloured Gaussian **noise**: an AR(2) process fitted to the autocorrelation of the real
//!   noise floor (σ ≈ 0.62);
//! - the **object**: a pole is one specular reflection from its front surface; a plant is
//!   many leaf reflectors spread over ≈ 50 cm with Rayleigh strengths and random phases. Every
//!   reflection also arrives once more by a path via the floor (the "reverb" packet of
//!   §1.4), one-way √(ρ² + H²) later, weaker at steep elevations.
//!
//! Reflections are the echo pulse (gamma-shaped envelope with a slow tail, fitted to the
//! Hilbert envelope of the real echoes) delayed by their one-way range ρ (1764.7 samples/m),
//! with spherical-type spreading ρ^−n, two-way absorption of 1.31 dB/m and a two-ear
//! directivity: each ear's axis points 30° to its side, so a positive azimuth (left) is
//! louder in the left ear.
//!
//! The constants are calibrated on the measured echoes in `../shared/echoes` (pole and plant
//! at 0.5 and 1 m); `tests/echo_calibration.rs` prints synthetic beside real figures and
//! checks them, and checks the generator against the measured bank at distances it was not
//! fitted on. Everything is seeded: a cell is a pure function of (seed, cell).

use super::{BankError, BankGrid, CellId, CellRecordings, EchoSource};
use crate::classes::ObjectClass;
use crate::npy::Matrix;
use crate::waveform::{METRES_PER_SAMPLE, SAMPLES, SAMPLE_RATE_HZ};
use brooks::{Rng, SeedTree};
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Envelope of a pulse: a gamma rise (t/tp)^k·e^{k(1−t/tp)} plus a tail
/// B·(1 − e^{−t/20})·e^{−t/τ}, t in samples from the onset.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PulseShape {
    /// Samples from onset to the peak of the gamma part.
    pub rise_samples: f64,
    /// Gamma shape k.
    pub shape: f64,
    /// Tail height relative to the gamma peak.
    pub tail_ratio: f64,
    /// Tail decay constant, samples.
    pub tail_samples: f64,
}

impl PulseShape {
    fn envelope(&self, t: f64) -> f64 {
        if t <= 0.0 {
            return 0.0;
        }
        let x = t / self.rise_samples;
        let gamma = (self.shape * (x.ln() + 1.0 - x)).exp();
        let tail = self.tail_ratio * (1.0 - (-t / 20.0).exp()) * (-t / self.tail_samples).exp();
        gamma + tail
    }

    /// Samples after which the envelope is negligible (< 1e-4 of its peak).
    fn length(&self) -> usize {
        (8.0 * self.rise_samples + 9.2 * self.tail_samples).ceil() as usize
    }
}

/// The floor path that makes the second ("reverb") packet.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FloorPath {
    /// H: the one-way extra range is √(ρ² + H²) − ρ (0.69 m fits 0.42 m at 0.5 m and 0.26 m at 1 m).
    pub height_m: f64,
    /// Strength of the floor path before its elevation loss.
    pub coefficient: f64,
    /// Width of the elevation loss exp(−(elevation/width)²), degrees.
    pub elevation_width_deg: f64,
    /// Cap on the floor/direct ratio (beyond the fitted range).
    pub max_ratio: f64,
}

impl FloorPath {
    /// (extra one-way range in m, amplitude ratio to the direct path) at one-way range ρ.
    pub fn at(&self, rho: f64) -> (f64, f64) {
        let rho = rho.max(1e-3);
        let via = rho.hypot(self.height_m);
        let elevation = self.height_m.atan2(rho).to_degrees();
        let spreading = (rho / via).powf(1.5);
        let ratio = self.coefficient * spreading * (-(elevation / self.elevation_width_deg).powi(2)).exp();
        (via - rho, ratio.min(self.max_ratio))
    }
}

/// Gains of the emitter beam and the two ears, in dB, as functions of azimuth.
///
/// The measured echoes are at 0° only, so the directivity is not calibrated on them. Bat-like
/// pinnae at 40 kHz are strongly directional, and the authors' later model (W
/// `Sensors/BatEcho`) lets each ear's gain fall to −35 dB within the field of view. Each ear
/// here loses `ear_loss_db`·((az − axis)/45°)² relative to straight ahead, floored at
/// `floor_db`: with 15 dB and axes at ±30°, the interaural level difference grows by about
/// 0.9 dB per degree (≈ 18 dB at 20°). With the approach loop's faithful turn law (2 °/step
/// per dB of the compressed IID) this steers onto a pole before contact; the 5 dB tried
/// first left the bat passing poles at 50–85° (docs/reference-model.md Q12; see the closing notes of
/// the SEN issue).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Directivity {
    /// Each ear's axis, degrees to its own side (left ear +, right ear −).
    pub ear_axis_deg: f64,
    /// An ear's loss 45° off its axis, dB.
    pub ear_loss_db: f64,
    /// The emitter's loss at ±45°, dB.
    pub emitter_loss_db: f64,
    /// No ear's gain falls below this, dB (W's −35 dB).
    pub floor_db: f64,
    /// Distance between the ears, m.
    pub ear_spacing_m: f64,
}

impl Directivity {
    /// Two-way gain (emitter × ear), dB, normalised to 0 dB straight ahead.
    pub fn gain_db(&self, azimuth_deg: f64, left_ear: bool) -> f64 {
        let axis = if left_ear {
            self.ear_axis_deg
        } else {
            -self.ear_axis_deg
        };
        let q = |a: f64| (a / 45.0).powi(2);
        let ear = (-self.ear_loss_db * (q(azimuth_deg - axis) - q(axis))).max(self.floor_db);
        -self.emitter_loss_db * q(azimuth_deg) + ear
    }

    /// The same as a linear amplitude factor.
    pub fn gain(&self, azimuth_deg: f64, left_ear: bool) -> f64 {
        10f64.powf(self.gain_db(azimuth_deg, left_ear) / 20.0)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoleModel {
    pub radius_m: f64,
    /// Amplitude of the gamma peak at ρ = 1 m.
    pub amplitude: f64,
    pub spreading_exponent: f64,
    /// Relative sd of the amplitude between repeats.
    pub amplitude_sd: f64,
    /// Sd of the arrival time between repeats, samples (small movements of the set-up).
    pub timing_sd_samples: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantModel {
    pub leaves: usize,
    /// Mean amplitude of a leaf's gamma peak at ρ = 1 m (Rayleigh-distributed per leaf).
    pub amplitude: f64,
    pub spreading_exponent: f64,
    /// Depth of the nearest leaves relative to the plant's centre (negative = nearer), m.
    pub front_m: f64,
    /// Mean extra depth of a leaf behind the front (exponential), m.
    pub depth_m: f64,
    /// Half-width of the foliage across the line of sight and vertically, m.
    pub half_width_m: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseModel {
    /// Standard deviation of the recorded noise.
    pub sd: f64,
    /// AR(2) coefficients: x[n] = a1·x[n−1] + a2·x[n−2] + e[n].
    pub ar: [f64; 2],
}

impl NoiseModel {
    /// Add AR(2) noise of standard deviation `sd` to `out` (after a 200-sample burn-in, so
    /// the process is stationary from the first sample).
    pub fn add_to(&self, rng: &mut Rng, out: &mut [f64]) {
        let [a1, a2] = self.ar;
        // Stationary variance of the AR(2) process per unit innovation variance.
        let var = (1.0 - a2) / ((1.0 + a2) * ((1.0 - a2).powi(2) - a1 * a1));
        let scale = if var.is_finite() && var > 0.0 {
            self.sd / var.sqrt()
        } else {
            0.0
        };
        let (mut x1, mut x2) = (0.0, 0.0);
        for i in 0..200 + out.len() {
            let x = a1 * x1 + a2 * x2 + normal(rng);
            (x2, x1) = (x1, x);
            if i >= 200 {
                out[i - 200] += scale * x;
            }
        }
    }
}

/// Every constant of the generator. Defaults are the calibrated values.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProceduralConfig {
    pub seed: u64,
    /// Repeats per cell (the paper: five measurements per combination).
    pub repeats: usize,
    pub carrier_hz: f64,
    pub emission_onset_sample: f64,
    pub emission_amplitude: f64,
    /// Relative sd of the emission amplitude between repeats.
    pub emission_jitter: f64,
    pub emission_pulse: PulseShape,
    pub echo_pulse: PulseShape,
    /// The acoustic centre of the head lies this far in front of the distance reference, m.
    pub range_offset_m: f64,
    pub absorption_db_per_m: f64,
    pub pole: PoleModel,
    pub plant: PlantModel,
    pub floor: FloorPath,
    pub directivity: Directivity,
    pub noise: NoiseModel,
    /// Static reflections of the head's mount and the room (one-way range m, amplitude).
    pub clutter: Vec<(f64, f64)>,
}

impl Default for ProceduralConfig {
    fn default() -> Self {
        Self {
            seed: 1,
            repeats: 5,
            carrier_hz: 40_200.0,
            emission_onset_sample: 60.0,
            emission_amplitude: 880.0,
            emission_jitter: 0.003,
            emission_pulse: PulseShape {
                rise_samples: 83.0,
                shape: 4.3,
                tail_ratio: 0.45,
                tail_samples: 150.0,
            },
            echo_pulse: PulseShape {
                rise_samples: 71.0,
                shape: 5.3,
                tail_ratio: 1.35,
                tail_samples: 135.0,
            },
            range_offset_m: 0.10,
            absorption_db_per_m: 1.31,
            pole: PoleModel {
                radius_m: 0.05,
                amplitude: 57.2,
                spreading_exponent: 1.17,
                amplitude_sd: 0.05,
                timing_sd_samples: 2.0,
            },
            plant: PlantModel {
                leaves: 60,
                amplitude: 8.0,
                spreading_exponent: 2.0,
                front_m: -0.19,
                depth_m: 0.15,
                half_width_m: 0.25,
            },
            floor: FloorPath {
                height_m: 0.69,
                coefficient: 1.42,
                elevation_width_deg: 50.7,
                max_ratio: 0.7,
            },
            directivity: Directivity {
                ear_axis_deg: 30.0,
                ear_loss_db: 15.0,
                emitter_loss_db: 6.0,
                floor_db: -35.0,
                ear_spacing_m: 0.02,
            },
            noise: NoiseModel {
                sd: 0.62,
                ar: [0.994, -0.713],
            },
            clutter: vec![(0.235, 28.0), (2.05, 4.0), (2.17, 3.0), (2.95, 3.5)],
        }
    }
}

/// One reflection as a microphone receives it.
#[derive(Clone, Copy, Debug)]
struct Arrival {
    onset_sample: f64,
    amplitude: f64,
    phase: f64,
}

/// A pulse envelope tabulated at 1/16 sample, linearly interpolated: rendering a plant
/// cell adds ~10⁶ envelope samples, and evaluating exp/ln for each would dominate the cost.
#[derive(Clone, Debug)]
struct EnvelopeTable {
    values: Vec<f64>,
}

impl EnvelopeTable {
    const PER_SAMPLE: f64 = 16.0;

    fn new(shape: &PulseShape) -> Self {
        let n = (shape.length() as f64 * Self::PER_SAMPLE) as usize + 2;
        Self {
            values: (0..n).map(|i| shape.envelope(i as f64 / Self::PER_SAMPLE)).collect(),
        }
    }

    /// The envelope `t` samples after the onset (0 outside the pulse).
    #[inline]
    fn at(&self, t: f64) -> f64 {
        let x = t * Self::PER_SAMPLE;
        if x.is_nan() || x < 0.0 {
            return 0.0;
        }
        let i = x as usize;
        match (self.values.get(i), self.values.get(i + 1)) {
            (Some(a), Some(b)) => a + (x - i as f64) * (b - a),
            _ => 0.0,
        }
    }

    /// Samples covered.
    fn len(&self) -> usize {
        (self.values.len() as f64 / Self::PER_SAMPLE) as usize
    }
}

/// The procedural echo source.
pub struct ProceduralSource {
    config: ProceduralConfig,
    grid: BankGrid,
    tree: SeedTree,
    /// e^{iω} per sample, for rendering carriers by rotation.
    step: (f64, f64),
    emission_table: EnvelopeTable,
    echo_table: EnvelopeTable,
}

impl ProceduralSource {
    pub fn new(config: ProceduralConfig) -> Self {
        Self::with_grid(config, BankGrid::reference())
    }

    pub fn with_grid(config: ProceduralConfig, grid: BankGrid) -> Self {
        let w = 2.0 * PI * config.carrier_hz / SAMPLE_RATE_HZ;
        let tree = SeedTree::new(config.seed).child("procedural-bank");
        let emission_table = EnvelopeTable::new(&config.emission_pulse);
        let echo_table = EnvelopeTable::new(&config.echo_pulse);
        Self {
            config,
            grid,
            tree,
            step: (w.cos(), w.sin()),
            emission_table,
            echo_table,
        }
    }

    pub fn config(&self) -> &ProceduralConfig {
        &self.config
    }

    /// Add one pulse to a recording: envelope × carrier, starting at a fractional sample.
    fn render(&self, table: &EnvelopeTable, arrival: Arrival, out: &mut [f64]) {
        if arrival.amplitude == 0.0 || !arrival.onset_sample.is_finite() {
            return;
        }
        let first = arrival.onset_sample.ceil().max(0.0) as usize;
        let last = (arrival.onset_sample + table.len() as f64)
            .min(out.len() as f64)
            .max(0.0) as usize;
        if first >= last {
            return;
        }
        // sin(ω(n − onset) + φ) by rotating a phasor one sample at a time.
        let w = 2.0 * PI * self.config.carrier_hz / SAMPLE_RATE_HZ;
        let start_phase = w * (first as f64 - arrival.onset_sample) + arrival.phase;
        let (mut c, mut s) = (start_phase.cos(), start_phase.sin());
        let (dc, ds) = self.step;
        for (k, v) in out[first..last].iter_mut().enumerate() {
            let t = (first + k) as f64 - arrival.onset_sample;
            *v += arrival.amplitude * table.at(t) * s;
            (c, s) = (c * dc - s * ds, s * dc + c * ds);
        }
    }

    fn absorption(&self, rho: f64) -> f64 {
        10f64.powf(-self.config.absorption_db_per_m * 2.0 * rho / 20.0)
    }

    fn onset_of(&self, rho: f64) -> f64 {
        self.config.emission_onset_sample + rho / METRES_PER_SAMPLE
    }

    /// One full recording of a cell of `class` (the background for `ClassId::BACKGROUND`).
    pub fn recording(&self, class: &ObjectClass, cell: CellId, row: usize, left_ear: bool) -> Vec<f64> {
        let c = &self.config;
        let mut out = vec![0.0; SAMPLES];
        let ear = if left_ear { 0 } else { 1 };
        let mut rng = self
            .tree
            .child("recording")
            .child(&class.name)
            .index((cell.distance_m * 100.0).round() as u64)
            .index(az_key(cell))
            .index(row as u64)
            .index(ear);
        if cell.aspect_deg != 0 {
            rng = rng.index(aspect_key(cell));
        }
        let mut rng = rng.rng();
        let emission_gain = 1.0 + c.emission_jitter * normal(&mut rng);
        let emission = Arrival {
            onset_sample: c.emission_onset_sample,
            amplitude: c.emission_amplitude * emission_gain,
            phase: 0.0,
        };
        self.render(&self.emission_table, emission, &mut out);
        for &(range_m, amplitude) in &c.clutter {
            self.render(
                &self.echo_table,
                Arrival {
                    onset_sample: self.onset_of(range_m),
                    amplitude,
                    phase: 1.0,
                },
                &mut out,
            );
        }
        let mut scene = Scene {
            source: self,
            cell,
            row,
            left_ear,
            arrivals: Vec::new(),
        };
        class.model.reflections(&mut scene);
        for a in scene.arrivals {
            self.render(&self.echo_table, a, &mut out);
        }
        c.noise.add_to(&mut rng, &mut out);
        out
    }
}

/// What a class's echo model ([`ProceduralObject`](crate::classes::ProceduralObject)) sees
/// of one recording: the cell, the repeat, the ear, the generator's constants, seeded streams,
/// and the geometry of the head; its reflections are rendered with every stage the classes
/// share (spreading, absorption, directivity, the floor path).
pub struct Scene<'a> {
    source: &'a ProceduralSource,
    cell: CellId,
    row: usize,
    left_ear: bool,
    arrivals: Vec<Arrival>,
}

impl Scene<'_> {
    /// The generator's constants (the reference classes read their models there).
    pub fn config(&self) -> &ProceduralConfig {
        &self.source.config
    }

    pub fn distance_m(&self) -> f64 {
        self.cell.distance_m
    }

    /// The object's azimuth, degrees, + = left.
    pub fn azimuth_deg(&self) -> f64 {
        self.cell.azimuth_deg as f64
    }

    /// The listener's bearing from the object's opening axis, degrees.
    pub fn aspect_deg(&self) -> f64 {
        self.cell.aspect_deg as f64
    }

    /// Which repeat this recording is (0-based).
    pub fn row(&self) -> usize {
        self.row
    }

    pub fn left_ear(&self) -> bool {
        self.left_ear
    }

    /// A stream for this cell and repeat, named by the model (`"pole"`): the same object in
    /// the same cell sounds the same in both ears.
    pub fn cell_rng(&self, stream: &str) -> Rng {
        let mut node = self
            .source
            .tree
            .child(stream)
            .index((self.cell.distance_m * 100.0).round() as u64)
            .index(az_key(self.cell))
            .index(self.row as u64);
        if self.cell.aspect_deg != 0 {
            node = node.index(aspect_key(self.cell));
        }
        node.rng()
    }

    /// A stream for this repeat only (the same object at every distance and azimuth: the
    /// plant's leaves).
    pub fn repeat_rng(&self, stream: &str) -> Rng {
        self.source.tree.child(stream).index(self.row as u64).rng()
    }

    /// A standard normal draw from `rng`.
    pub fn normal(&self, rng: &mut Rng) -> f64 {
        normal(rng)
    }

    /// The unit vectors along the line of sight to the object and across it (to the left),
    /// in the head's frame (x ahead, y left).
    pub fn axes(&self) -> ((f64, f64), (f64, f64)) {
        let az = self.azimuth_deg().to_radians();
        ((az.cos(), az.sin()), (-az.sin(), az.cos()))
    }

    /// One-way range of a point of the head's frame (m; z up): half the path
    /// emitter → point → this ear, minus the head's offset.
    pub fn range_of(&self, x: f64, y: f64, z: f64) -> f64 {
        let c = &self.source.config;
        let ear_y = if self.left_ear {
            0.5 * c.directivity.ear_spacing_m
        } else {
            -0.5 * c.directivity.ear_spacing_m
        };
        let out_path = (x * x + y * y + z * z).sqrt();
        let in_path = (x * x + (y - ear_y) * (y - ear_y) + z * z).sqrt();
        0.5 * (out_path + in_path) - c.range_offset_m
    }

    /// A reflection at one-way range `rho` (m) of `strength` (the pulse amplitude at 1 m),
    /// falling as ρ^−`exponent`, from `azimuth_deg`: rendered with two-way absorption and the
    /// ear's directivity, once by the direct path and once by the floor (§1.4's second
    /// packet). `jitter` moves the arrival, samples.
    pub fn reflect(&mut self, rho: f64, strength: f64, exponent: f64, phase: f64, azimuth_deg: f64, jitter: f64) {
        if rho <= 0.0 {
            return;
        }
        let source = self.source;
        let c = &source.config;
        let amplitude =
            strength * rho.powf(-exponent) * source.absorption(rho) * c.directivity.gain(azimuth_deg, self.left_ear);
        let onset = source.onset_of(rho) + jitter;
        self.arrivals.push(Arrival {
            onset_sample: onset,
            amplitude,
            phase,
        });
        let (extra, ratio) = c.floor.at(rho);
        self.arrivals.push(Arrival {
            onset_sample: onset + extra / METRES_PER_SAMPLE,
            amplitude: amplitude * ratio,
            phase,
        });
    }
}

fn az_key(cell: CellId) -> u64 {
    (cell.azimuth_deg + 1000) as u64
}

fn aspect_key(cell: CellId) -> u64 {
    (cell.aspect_deg + 1000) as u64
}

fn normal(rng: &mut Rng) -> f64 {
    StandardNormal.sample(rng)
}

impl EchoSource for ProceduralSource {
    fn describe(&self) -> String {
        format!("procedural(seed {})", self.config.seed)
    }

    fn grid(&self) -> &BankGrid {
        &self.grid
    }

    /// Any distance and aspect (the generator renders whatever it is asked); the azimuths of
    /// its grid only (the directivity is defined over the field of view).
    fn recordings(&self, class: &ObjectClass, cell: CellId) -> Result<CellRecordings, BankError> {
        if !self.grid.azimuths_deg.contains(&cell.azimuth_deg) {
            return Err(BankError::OffGrid {
                cell: format!("{} at {} m, {}°", class.name, cell.distance_m, cell.azimuth_deg),
            });
        }
        let rows = self.config.repeats.max(1);
        let matrix = |left: bool| {
            let data = (0..rows).flat_map(|r| self.recording(class, cell, r, left)).collect();
            Matrix {
                rows,
                columns: SAMPLES,
                data,
            }
        };
        Ok(CellRecordings {
            left: matrix(true),
            right: matrix(false),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::classes::{reference, ClassId};

    fn pole_cell(azimuth_deg: i32) -> CellId {
        CellId {
            class: ClassId(1),
            distance_m: 1.0,
            azimuth_deg,
            aspect_deg: 0,
        }
    }

    #[test]
    fn recordings_are_a_pure_function_of_seed_and_cell() {
        let source = ProceduralSource::new(ProceduralConfig::default());
        let (pole, cell) = (reference::pole(), pole_cell(10));
        assert_eq!(
            source.recording(&pole, cell, 2, true),
            source.recording(&pole, cell, 2, true)
        );
        assert_ne!(
            source.recording(&pole, cell, 2, true),
            source.recording(&pole, cell, 3, true)
        );
        let other = ProceduralSource::new(ProceduralConfig {
            seed: 2,
            ..ProceduralConfig::default()
        });
        assert_ne!(
            source.recording(&pole, cell, 2, true),
            other.recording(&pole, cell, 2, true)
        );
    }

    #[test]
    fn a_pole_on_the_left_is_louder_in_the_left_ear() {
        let source = ProceduralSource::new(ProceduralConfig::default());
        let (pole, cell) = (reference::pole(), pole_cell(20));
        let energy = |left: bool| {
            source.recording(&pole, cell, 0, left)[1400..2000]
                .iter()
                .map(|v| v * v)
                .sum::<f64>()
        };
        assert!(energy(true) > 2.0 * energy(false));
        let d = source.config().directivity;
        assert!(d.gain_db(0.0, true).abs() < 1e-12 && d.gain_db(0.0, false).abs() < 1e-12);
        assert!((d.gain_db(20.0, true) - d.gain_db(-20.0, false)).abs() < 1e-12);
    }

    #[test]
    fn the_floor_path_matches_the_measured_second_packet() {
        // Measured: ≈0.42 m after the main packet at 0.5 m, ≈0.26 m at 1 m (ρ ≈ r − 0.15).
        let f = ProceduralConfig::default().floor;
        assert!((f.at(0.35).0 - 0.42).abs() < 0.03);
        assert!((f.at(0.85).0 - 0.25).abs() < 0.03);
        assert!(f.at(0.35).1 < 0.15 && f.at(0.85).1 > 0.4);
    }
}
