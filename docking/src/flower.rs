//! The flower: an oriented acoustic beacon, registered as the object class `flower`.
//!
//! Bat-pollinated flowers that advertise themselves to echolocating bats do it with shape: the
//! dish-shaped leaf of *Marcgravia evenia* returns a loud echo whose spectral signature stays
//! nearly the same over a wide range of angles (Simon et al., Science 2011), and the concave
//! vexillum of *Mucuna holtonii* acts as a retro-reflector (von Helversen & von Helversen,
//! Nature 1999). The model keeps what a docking bat can use of that:
//!
//! - **an opening cone**: within `cone_deg` of the opening axis, two surfaces answer the call
//!   (the rim and the back of the dish) with a strong echo; outside, only the rim's edge,
//!   `outside_db` weaker and single;
//! - **a fixed ripple**: the two surfaces lie `depth_half_waves` half wavelengths of the
//!   carrier apart along the line of sight at every aspect inside the cone (the retro-reflector:
//!   the concave shape sends back both paths alike), so their echoes interfere into the same
//!   spectral pattern at every distance and angle: a notch at the carrier between two peaks
//!   `c / (4·depth)` on either side of it (12.5 half waves: ±1.6 kHz);
//! - **coherence**: both surfaces share the repeat's timing jitter and strength, so the pattern
//!   does not change from call to call. The plants' foliage, by contrast, is many leaves at
//!   random depths whose interference changes with angle and from repeat to repeat.
//!
//! Its echoes are rendered by the embedded procedural bank like the reference classes' (two
//! ears, 7000 samples at 300 kHz, the emission leak, room clutter and noise), so that
//! `brooks echo synth --class flower` writes them like any class.

use brooks_worlds::classes::{ClassLook, ObjectClass, ProceduralObject, Shape, WindowTable};
use brooks_worlds::echo_bank::procedural::Scene;
use brooks_worlds::synthesis::windows::Window;
use brooks_worlds::waveform::SPEED_OF_SOUND_M_S;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// The class's name in arenas, tasks and `brooks echo synth --class`.
pub const FLOWER: &str = "flower";

/// The carrier of the default procedural bank's calls, Hz, for the figures quoted in docs and
/// tests; the echo model reads the carrier of the bank that renders it
/// (`ProceduralConfig::carrier_hz`), so that the notch stays on it.
pub const CARRIER_HZ: f64 = 40_200.0;

/// The flower's echo model. Units in the names; strengths are the pulse amplitude at 1 m in
/// the recordings' units (the pole's is 57.2).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlowerModel {
    /// The rim's echo strength inside the cone.
    pub strength: f64,
    /// The back surface's strength relative to the rim's (1: the notches are complete).
    pub back_ratio: f64,
    /// The one-way distance between the two surfaces, in half wavelengths of the carrier:
    /// a half-integer puts a notch on the carrier between two peaks (a split spectrum that
    /// no single reflector makes), an integer a peak.
    pub depth_half_waves: f64,
    /// Half-angle of the opening cone, degrees from the opening axis.
    pub cone_deg: f64,
    /// Width of the cone's soft edge, degrees (the strength falls over ± half of it).
    pub edge_deg: f64,
    /// The echo outside the cone, dB relative to the rim's inside it.
    pub outside_db: f64,
    /// Spreading exponent of the echo (the pole's: 1.17).
    pub spreading_exponent: f64,
    /// Relative sd of the strength between repeats.
    pub strength_sd: f64,
    /// Sd of the arrival time between repeats, samples (shared by both surfaces).
    pub timing_sd_samples: f64,
}

impl Default for FlowerModel {
    fn default() -> Self {
        Self {
            strength: 120.0,
            back_ratio: 1.0,
            depth_half_waves: 12.5,
            cone_deg: 45.0,
            edge_deg: 10.0,
            outside_db: -20.0,
            spreading_exponent: 1.17,
            strength_sd: 0.05,
            timing_sd_samples: 2.0,
        }
    }
}

impl FlowerModel {
    /// The one-way distance between the rim and the back of the dish for calls on the
    /// default carrier, m.
    pub fn depth_m(&self) -> f64 {
        self.depth_at(CARRIER_HZ)
    }

    /// The same for calls on `carrier_hz`, m.
    pub fn depth_at(&self, carrier_hz: f64) -> f64 {
        self.depth_half_waves * SPEED_OF_SOUND_M_S / (2.0 * carrier_hz)
    }

    /// The two-way delay between the two surfaces' echoes, s: the ripple's period in
    /// frequency is its inverse.
    pub fn delay_s(&self) -> f64 {
        2.0 * self.depth_m() / SPEED_OF_SOUND_M_S
    }

    /// How much of the inside echo the listener at `aspect_deg` from the opening axis hears:
    /// 1 well inside the cone, a raised-cosine edge of `edge_deg`, and 0 outside.
    pub fn opening(&self, aspect_deg: f64) -> f64 {
        let a = aspect_deg.abs();
        let half = 0.5 * self.edge_deg.max(0.0);
        if a <= self.cone_deg - half {
            1.0
        } else if a >= self.cone_deg + half {
            0.0
        } else {
            let x = (a - (self.cone_deg - half)) / self.edge_deg;
            0.5 * (1.0 + (std::f64::consts::PI * x).cos())
        }
    }

    /// Whether its parameters make a flower: finite, positive strength and cone.
    pub fn check(&self) -> Result<(), String> {
        let finite = [
            self.strength,
            self.back_ratio,
            self.depth_half_waves,
            self.cone_deg,
            self.edge_deg,
            self.outside_db,
            self.spreading_exponent,
            self.strength_sd,
            self.timing_sd_samples,
        ]
        .iter()
        .all(|v| v.is_finite());
        if !finite {
            return Err("every parameter of the flower must be finite".into());
        }
        if !(self.cone_deg > 0.0 && self.cone_deg <= 180.0) {
            return Err(format!("its cone must be in (0, 180]°, got {}", self.cone_deg));
        }
        if self.strength <= 0.0 || self.depth_half_waves <= 0.0 {
            return Err("its strength and depth must be positive".into());
        }
        Ok(())
    }
}

/// No [`ProceduralObject::cache_key`]: banks with flowers stay off the disk cache and build
/// their cells lazily. The flower has 21,840 cells (10 distances × 91 azimuths × 24
/// aspects); a snapshot must build all of them and comes to 1 GB per bank seed. Measured in
/// a release build (`brooks compare docking/specs/meadow.toml --episodes 500 --arbiters
/// subsumption`, AMD EPYC, 2 cores): 46 s with an empty cache (building the snapshot), 9.4 s
/// with the snapshot, 14.9 s lazily without it; a test build took 38 s to build the snapshot
/// where a short battery needs 0.8 s.
impl ProceduralObject for FlowerModel {
    fn reflections(&self, scene: &mut Scene<'_>) {
        let mut rng = scene.cell_rng(FLOWER);
        let jitter = self.timing_sd_samples * scene.normal(&mut rng);
        let strength = self.strength * (1.0 + self.strength_sd * scene.normal(&mut rng));
        let (dir, _) = scene.axes();
        let d = scene.distance_m();
        let rim = scene.range_of(d * dir.0, d * dir.1, 0.0);
        let azimuth = scene.azimuth_deg();
        let inside = self.opening(scene.aspect_deg());
        let outside = 10f64.powf(self.outside_db / 20.0);
        let rim_strength = strength * (outside + (1.0 - outside) * inside);
        scene.reflect(rim, rim_strength, self.spreading_exponent, 0.0, azimuth, jitter);
        if inside > 0.0 {
            let back = strength * self.back_ratio * inside;
            let depth = self.depth_at(scene.config().carrier_hz);
            scene.reflect(rim + depth, back, self.spreading_exponent, 0.0, azimuth, jitter);
        }
    }
}

/// The distances the flower is rendered at, m: every 0.25 m from 0.25 to 2.5 m, as the pole.
pub fn distances_m() -> Vec<f64> {
    (1..=10).map(|i| 0.25 * f64::from(i)).collect()
}

/// The aspects it is rendered at: every 15°, so that the cone's edge is resolved.
pub fn aspects_deg() -> Vec<i32> {
    (-180..180).step_by(15).collect()
}

/// The flower class: its model, its grid, and its size. A bat whose head comes within
/// `contact_radius_m` of its centre touches it: docked, or hit from the wrong side, as the
/// task's labeller judges from the contact's aspect and speed.
pub fn flower(model: FlowerModel) -> Result<ObjectClass, String> {
    model.check()?;
    let windows = distances_m()
        .into_iter()
        .map(|d| {
            (
                d,
                // From just before the rim (the head's acoustic centre lies 0.1 m ahead) to
                // past the back surface's floor path.
                Window {
                    start_m: d - 0.2,
                    end_m: d + 0.4,
                },
            )
        })
        .collect();
    Ok(ObjectClass {
        name: FLOWER.into(),
        folder: FLOWER.into(),
        aliases: Vec::new(),
        contact_radius_m: CONTACT_RADIUS_M,
        body_radius_m: 0.05,
        distances_m: distances_m(),
        aspects_deg: aspects_deg(),
        windows: Arc::new(WindowTable { windows }),
        model: Arc::new(model),
        // Drawn as what it is, a bloom, whatever role a task gives it.
        look: Some(ClassLook {
            colour: "#c2185b".into(),
            shape: Shape::Disc,
        }),
    })
}

/// A head within this of the flower's centre touches it, m: "within a few cm" of the
/// corolla.
pub const CONTACT_RADIUS_M: f64 = 0.08;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ripple_notches_the_carrier() {
        let m = FlowerModel::default();
        // 12.5 half waves: the delay is 12.5 carrier periods, so the two echoes cancel at the
        // carrier and add 1/(2·delay) = 1.6 kHz to either side.
        assert!((m.delay_s() * CARRIER_HZ - 12.5).abs() < 1e-9);
        assert!((m.depth_m() - 0.0529).abs() < 1e-3);
        assert!((0.5 / m.delay_s() - 1608.0).abs() < 1.0);
    }

    #[test]
    fn the_opening_falls_from_one_to_zero_across_the_edge() {
        let m = FlowerModel::default();
        assert_eq!(m.opening(0.0), 1.0);
        assert_eq!(m.opening(-40.0), 1.0);
        assert!((m.opening(45.0) - 0.5).abs() < 1e-12);
        assert_eq!(m.opening(50.0), 0.0);
        assert_eq!(m.opening(180.0), 0.0);
        let mut last = 1.0;
        for a in 0..=180 {
            let o = m.opening(a as f64);
            assert!(o <= last && (0.0..=1.0).contains(&o));
            last = o;
        }
    }

    #[test]
    fn bad_parameters_are_refused_with_the_reason() {
        let negative = FlowerModel {
            cone_deg: -10.0,
            ..FlowerModel::default()
        };
        assert!(flower(negative).unwrap_err().contains("cone must be in (0, 180]"));
        let nan = FlowerModel {
            strength: f64::NAN,
            ..FlowerModel::default()
        };
        assert!(flower(nan).unwrap_err().contains("finite"));
        let class = flower(FlowerModel::default()).unwrap();
        assert!(class.is_oriented());
    }
}
