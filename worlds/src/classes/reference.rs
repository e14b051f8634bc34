//! The classes of the reference model (docs/reference-model.md §1.2, §1.4, §5.5): the pole
//! (the food) and the plant (the obstacle), with the reference code's synthesis rules and
//! the procedural bank's echo models. `brooks-bat` registers them.

use super::{EchoWindows, ObjectClass, Piece, ProceduralObject, WindowTable};
use crate::echo_bank::procedural::Scene;
use crate::synthesis::shift::{self, Placement};
use crate::synthesis::windows::{self, Window};
use crate::waveform::sample_at_range;
use rand::Rng as _;
use std::f64::consts::PI;
use std::sync::Arc;

/// The pole and the plant touch a body within 0.4 m of their centre (code S `BatStatus`:
/// `pole_radius = plant_radius = 0.4`).
pub const CONTACT_RADIUS_M: f64 = 0.4;

/// The recording distances of §1.2: pole 0.25–2.5 m, plant 0.5–2.5 m, 0.25 m apart.
fn grid(first: u32) -> Vec<f64> {
    (first..=10).map(|i| 0.25 * i as f64).collect()
}

/// The food: a cardboard pole 10 cm across.
pub fn pole() -> ObjectClass {
    ObjectClass {
        name: "pole".into(),
        folder: "pole".into(),
        aliases: Vec::new(),
        contact_radius_m: CONTACT_RADIUS_M,
        body_radius_m: 0.05,
        distances_m: grid(1),
        aspects_deg: vec![0],
        windows: Arc::new(PoleWindows),
        model: Arc::new(PoleReflector),
        look: None,
    }
}

/// The obstacle: an artificial plant of about 50 cm (`planter` in the authors' layout).
pub fn plant() -> ObjectClass {
    ObjectClass {
        name: "plant".into(),
        folder: "planter".into(),
        aliases: Vec::new(),
        contact_radius_m: CONTACT_RADIUS_M,
        body_radius_m: 0.25,
        distances_m: grid(2),
        aspects_deg: vec![0],
        windows: Arc::new(plant_windows()),
        model: Arc::new(Foliage),
        look: None,
    }
}

/// The plant's rule is a plain window table: one window per distance, the recording just
/// below the object (clamped up to 0.5 m), moved by the §1.4 shift.
pub fn plant_windows() -> WindowTable {
    WindowTable {
        windows: grid(2)
            .into_iter()
            .filter_map(|d| windows::plant(d).map(|w| (d, w)))
            .collect(),
    }
}

/// A pole's second packet arrives 1.134·e^(−2.532·r) + 0.14 m after the main one (code E).
fn reverb_delay_m(r: f64) -> f64 {
    1.134 * (-2.532 * r).exp() + 0.14
}

/// The pole's rule (§1.4): the main packet, and below 2.5 m its second packet — for
/// 0.5 ≤ r < 1 the next reference's second-packet window, cut from this recording with a
/// scalar gain 1.2·(r − r2) + 0.7; for r < 0.5 unattenuated; for r ≥ 1 with the usual
/// absorption and spreading.
pub struct PoleWindows;

impl EchoWindows for PoleWindows {
    fn reference_distance(&self, r: f64) -> f64 {
        let r_ref = if 4.0 * r < 10.0 { (4.0 * r).floor() / 4.0 } else { 2.5 };
        r_ref.max(0.25)
    }

    fn pieces(&self, r_ref: f64, r: f64, out: &mut Vec<Piece>) {
        out.clear();
        let window = |w: Window| {
            let (s, e) = w.samples();
            (s, e.saturating_sub(s))
        };
        let Some(main) = windows::pole_main(r_ref) else {
            return;
        };
        let (s, len) = window(main);
        out.push(Piece {
            from: s,
            len,
            placement: Placement::shift(main.start_m, r_ref, r, 1.0),
        });
        if r >= 2.5 {
            return;
        }
        if (0.5..1.0).contains(&r) {
            let r2 = if r < 0.75 { 0.75 } else { 1.0 };
            if let (Some(rev), Some(main2)) = (windows::pole_reverb(r2), windows::pole_main(r2)) {
                let (s, len) = window(rev);
                let to = sample_at_range(main2.start_m + (r - r2) + reverb_delay_m(r));
                let placement = Placement {
                    from: s,
                    to,
                    gain: 1.2 * (r - r2) + 0.7,
                    spreading: false,
                };
                out.push(Piece {
                    from: s,
                    len,
                    placement,
                });
            }
        } else if let Some(rev) = windows::pole_reverb(r_ref) {
            let (s, len) = window(rev);
            let to = sample_at_range(main.start_m + (r - r_ref) + reverb_delay_m(r));
            let placement = if r >= 1.0 {
                Placement {
                    from: s,
                    to,
                    gain: shift::absorption(r - r_ref),
                    spreading: true,
                }
            } else {
                Placement {
                    from: s,
                    to,
                    gain: 1.0,
                    spreading: false,
                }
            };
            out.push(Piece {
                from: s,
                len,
                placement,
            });
        }
    }

    fn echo_windows(&self, r_ref: f64) -> Vec<Window> {
        windows::pole_main(r_ref)
            .into_iter()
            .chain(windows::pole_reverb(r_ref))
            .collect()
    }

    /// For the recordings at 0.5 and 0.75 m this includes the second-packet windows of 0.75
    /// and 1.0 m, which the reference code cuts from them.
    fn span(&self, r_ref: f64) -> (usize, usize) {
        let mut w = self.echo_windows(r_ref);
        let borrowed = if (r_ref - 0.5).abs() < 1e-9 {
            windows::pole_reverb(0.75)
        } else if (r_ref - 0.75).abs() < 1e-9 {
            windows::pole_reverb(1.0)
        } else {
            None
        };
        w.extend(borrowed);
        let start = w.iter().map(|w| w.samples().0).min().unwrap_or(0);
        let end = w.iter().map(|w| w.samples().1).max().unwrap_or(0);
        (start, end.max(start))
    }
}

/// The pole's echo in the procedural bank: one specular reflection from its front surface.
pub struct PoleReflector;

impl ProceduralObject for PoleReflector {
    // Its parameters are the generator's (`ProceduralConfig::pole`), its code in this crate's
    // source fingerprint.
    fn cache_key(&self) -> Option<String> {
        Some("pole reflector".into())
    }

    fn reflections(&self, scene: &mut Scene<'_>) {
        let pole = scene.config().pole;
        let mut rng = scene.cell_rng("pole");
        let jitter = pole.timing_sd_samples * scene.normal(&mut rng);
        let strength = pole.amplitude * (1.0 + pole.amplitude_sd * scene.normal(&mut rng));
        let (dir, _) = scene.axes();
        let d = scene.distance_m();
        let rho = scene.range_of(d * dir.0, d * dir.1, 0.0) - pole.radius_m;
        let azimuth = scene.azimuth_deg();
        scene.reflect(rho, strength, pole.spreading_exponent, 0.0, azimuth, jitter);
    }
}

/// The plant's echo in the procedural bank: many leaf reflectors spread over ≈ 50 cm with
/// Rayleigh strengths and random phases, the same plant at every distance and azimuth (the
/// repeats are different orientations of it).
pub struct Foliage;

impl ProceduralObject for Foliage {
    // As for the pole: parameters in `ProceduralConfig::plant`, code in the fingerprint.
    fn cache_key(&self) -> Option<String> {
        Some("foliage".into())
    }

    fn reflections(&self, scene: &mut Scene<'_>) {
        let p = scene.config().plant;
        let mut rng = scene.repeat_rng("plant");
        let (dir, across) = scene.axes();
        let distance = scene.distance_m();
        for _ in 0..p.leaves {
            let exp: f64 = -rng.gen::<f64>().max(1e-12).ln();
            let rayleigh = (-2.0 * rng.gen::<f64>().max(1e-12).ln()).sqrt() / (PI / 2.0).sqrt();
            let depth_m = p.front_m + p.depth_m * exp;
            let across_m = rng.gen_range(-p.half_width_m..=p.half_width_m);
            let up_m = rng.gen_range(-p.half_width_m..=p.half_width_m);
            let phase = rng.gen_range(0.0..2.0 * PI);
            let r = distance + depth_m;
            let (x, y) = (r * dir.0 + across_m * across.0, r * dir.1 + across_m * across.1);
            let rho = scene.range_of(x, y, up_m);
            let azimuth_deg = y.atan2(x).to_degrees();
            scene.reflect(
                rho,
                p.amplitude * rayleigh,
                p.spreading_exponent,
                phase,
                azimuth_deg,
                0.0,
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_distance_rounds_down_with_the_clamps() {
        let (pole, plant) = (PoleWindows, plant_windows());
        assert_eq!(pole.reference_distance(1.37), 1.25);
        assert_eq!(pole.reference_distance(2.5), 2.5);
        assert_eq!(pole.reference_distance(0.1), 0.25);
        assert_eq!(plant.reference_distance(0.3), 0.5);
        assert_eq!(plant.reference_distance(0.99), 0.75);
        assert_eq!(plant.reference_distance(3.1), 2.5);
    }

    /// The plant's table gives the reference code's rule ⌊4r⌋/4 (2.5 beyond, 0.5 below),
    /// bit for bit, over every range synthesis meets.
    #[test]
    fn the_plant_table_is_the_reference_rule() {
        let plant = plant_windows();
        for i in 0..30_000 {
            let r = i as f64 * 1e-4;
            let reference = if 4.0 * r < 10.0 { (4.0 * r).floor() / 4.0 } else { 2.5 }.max(0.5);
            assert_eq!(plant.reference_distance(r).to_bits(), reference.to_bits(), "r = {r}");
        }
    }

    #[test]
    fn spans_cover_the_windows() {
        let (s, e) = PoleWindows.span(0.5);
        assert_eq!(s, sample_at_range(0.38));
        assert_eq!(e, sample_at_range(1.15));
        assert_eq!(
            plant_windows().span(2.5),
            (sample_at_range(2.24), sample_at_range(2.72))
        );
        assert!(windows::pole_reverb(2.5).is_none());
    }
}
