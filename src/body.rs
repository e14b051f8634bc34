//! Bodies: how a motor command moves a pose over one step.
//!
//! Both bodies integrate the way the reference code does (docs/reference-model.md §4.3): rotate
//! first, then translate along the NEW heading. The differential drive adds per-wheel
//! gains, drawn once per episode, that turn a commanded (v, ω) into the (v′, ω′) a real
//! robot with imperfect wheels would do (§4.4, paper eq. 2–4).

use crate::pose::{wrap_half_turn, Pose};
use crate::seed::Rng;
use crate::MotorCommand;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

/// A body turns a command into motion. `reset` is called once per episode, before the first
/// step, with the body's own random stream (actuation noise is drawn there, never per step).
///
/// A robot whose wheels slip by a factor drawn once per episode, in [0.9, 1]:
///
/// ```
/// use brooks::body::rotate_then_translate;
/// use brooks::{Body, MotorCommand, Pose, Rng, SeedTree};
/// use rand::Rng as _;
///
/// struct Slipping {
///     /// Executed over commanded forward speed, this episode.
///     gain: f64,
/// }
///
/// impl Body for Slipping {
///     fn reset(&mut self, rng: &mut Rng) {
///         self.gain = rng.gen_range(0.9..=1.0);
///     }
///     fn apply(&self, pose: Pose, command: MotorCommand, dt_s: f64) -> Pose {
///         rotate_then_translate(pose, self.gain * command.linear_m_s, command.angular_rad_s, dt_s)
///     }
/// }
///
/// let episode = |seed: u64| {
///     let mut body = Slipping { gain: 1.0 };
///     body.reset(&mut SeedTree::new(seed).child("body").rng());
///     body.apply(Pose::new(0.0, 0.0, 0.0), MotorCommand::new(2.0, 0.0), 1.0) // east at 2 m/s for 1 s
/// };
/// let end = episode(7);
/// assert!((1.8..=2.0).contains(&end.x_m()) && end.y_m() == 0.0);
/// assert_eq!(episode(7), end); // the same seed, the same wheels
/// ```
pub trait Body {
    fn reset(&mut self, _rng: &mut Rng) {}
    /// The pose after executing `command` for `dt_s` seconds from `pose`.
    fn apply(&self, pose: Pose, command: MotorCommand, dt_s: f64) -> Pose;
}

/// Rotate, then translate: θ ← wrap(θ + ω·dt); x ← x + v·dt·cos θ; y ← y + v·dt·sin θ.
pub fn rotate_then_translate(pose: Pose, linear_m_s: f64, angular_rad_s: f64, dt_s: f64) -> Pose {
    let heading_rad = wrap_half_turn(pose.heading_rad + angular_rad_s * dt_s);
    pose.turned_and_moved(heading_rad, linear_m_s * dt_s)
}

/// The ideal point body of the reference model.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Unicycle;

impl Body for Unicycle {
    fn apply(&self, pose: Pose, command: MotorCommand, dt_s: f64) -> Pose {
        rotate_then_translate(pose, command.linear_m_s, command.angular_rad_s, dt_s)
    }
}

/// Standard deviations of the per-wheel gains, each drawn from N(1, sd) per episode.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuationNoise {
    /// γ of the paper (wheel-diameter error), 0.1 in the Monte Carlo test.
    pub diameter_gain_sd: f64,
    /// δ of the paper (wheel-speed error), 0.05 in the Monte Carlo test.
    pub speed_gain_sd: f64,
}

/// The gains of one episode. Only the product γ·δ of each wheel enters the kinematics.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct WheelGains {
    pub left_diameter: f64,
    pub right_diameter: f64,
    pub left_speed: f64,
    pub right_speed: f64,
}

impl WheelGains {
    pub const IDEAL: Self = Self {
        left_diameter: 1.0,
        right_diameter: 1.0,
        left_speed: 1.0,
        right_speed: 1.0,
    };
}

/// A two-wheeled body with wheelbase `wheelbase_m` and optional actuation noise.
#[derive(Clone, Debug, PartialEq)]
pub struct DifferentialDrive {
    pub wheelbase_m: f64,
    pub noise: Option<ActuationNoise>,
    gains: WheelGains,
}

impl DifferentialDrive {
    pub fn new(wheelbase_m: f64, noise: Option<ActuationNoise>) -> Self {
        Self {
            wheelbase_m,
            noise,
            gains: WheelGains::IDEAL,
        }
    }

    /// The gains drawn at the last reset (ideal before the first).
    pub fn gains(&self) -> WheelGains {
        self.gains
    }

    /// (v′, ω′) actually executed for a commanded (v, ω): paper eq. 2–4.
    pub fn executed(&self, command: MotorCommand) -> MotorCommand {
        let half = 0.5 * self.wheelbase_m;
        let v_left = command.linear_m_s - half * command.angular_rad_s;
        let v_right = command.linear_m_s + half * command.angular_rad_s;
        let g = self.gains;
        let left = g.left_diameter * g.left_speed * v_left;
        let right = g.right_diameter * g.right_speed * v_right;
        MotorCommand {
            linear_m_s: 0.5 * (right + left),
            angular_rad_s: (right - left) / self.wheelbase_m,
        }
    }
}

impl Body for DifferentialDrive {
    fn reset(&mut self, rng: &mut Rng) {
        self.gains = match self.noise {
            None => WheelGains::IDEAL,
            Some(noise) => {
                // Normal::new only fails for a negative or non-finite sd, which spec
                // validation rules out; fall back to ideal wheels rather than panic.
                let draw = |sd: f64, rng: &mut Rng| Normal::new(1.0, sd).map(|n| n.sample(rng)).unwrap_or(1.0);
                // Order of draws is part of the seeded contract: γL, γR, δL, δR.
                let left_diameter = draw(noise.diameter_gain_sd, rng);
                let right_diameter = draw(noise.diameter_gain_sd, rng);
                let left_speed = draw(noise.speed_gain_sd, rng);
                let right_speed = draw(noise.speed_gain_sd, rng);
                WheelGains {
                    left_diameter,
                    right_diameter,
                    left_speed,
                    right_speed,
                }
            }
        };
    }

    fn apply(&self, pose: Pose, command: MotorCommand, dt_s: f64) -> Pose {
        let executed = self.executed(command);
        rotate_then_translate(pose, executed.linear_m_s, executed.angular_rad_s, dt_s)
    }
}

/// A body as specs describe it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum BodySpec {
    #[default]
    Unicycle,
    DifferentialDrive {
        wheelbase_m: f64,
        #[serde(default)]
        noise: Option<ActuationNoise>,
    },
}

/// A body built from its spec: one concrete type so worlds need no boxing.
#[derive(Clone, Debug, PartialEq)]
pub enum BodyModel {
    Unicycle(Unicycle),
    DifferentialDrive(DifferentialDrive),
}

impl BodyModel {
    pub fn from_spec(spec: &BodySpec) -> Self {
        match *spec {
            BodySpec::Unicycle => Self::Unicycle(Unicycle),
            BodySpec::DifferentialDrive { wheelbase_m, noise } => {
                Self::DifferentialDrive(DifferentialDrive::new(wheelbase_m, noise))
            }
        }
    }

    /// The wheel gains of this episode, for the trace (ideal for a unicycle).
    pub fn gains(&self) -> WheelGains {
        match self {
            Self::Unicycle(_) => WheelGains::IDEAL,
            Self::DifferentialDrive(d) => d.gains(),
        }
    }
}

impl Body for BodyModel {
    fn reset(&mut self, rng: &mut Rng) {
        match self {
            Self::Unicycle(b) => b.reset(rng),
            Self::DifferentialDrive(b) => b.reset(rng),
        }
    }

    fn apply(&self, pose: Pose, command: MotorCommand, dt_s: f64) -> Pose {
        match self {
            Self::Unicycle(b) => b.apply(pose, command, dt_s),
            Self::DifferentialDrive(b) => b.apply(pose, command, dt_s),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::SeedTree;
    use approx::assert_relative_eq;

    #[test]
    fn unicycle_rotates_before_translating() {
        // Facing east, turning 90°/step and moving 1 m/step ends one metre NORTH.
        let p = Unicycle.apply(
            Pose::new(0.0, 0.0, 0.0),
            MotorCommand::new(50.0, 50.0 * 90f64.to_radians()),
            0.02,
        );
        assert_relative_eq!(p.x_m(), 0.0, epsilon = 1e-12);
        assert_relative_eq!(p.y_m(), 1.0, epsilon = 1e-12);
        assert_relative_eq!(p.heading_deg(), 90.0, epsilon = 1e-12);
    }

    #[test]
    fn ideal_differential_drive_equals_unicycle() {
        let drive = DifferentialDrive::new(0.25, None);
        let cmd = MotorCommand::new(2.5, 3.0);
        let p0 = Pose::new(1.0, 2.0, 0.3);
        assert_eq!(drive.apply(p0, cmd, 0.02), Unicycle.apply(p0, cmd, 0.02));
    }

    #[test]
    fn faster_right_wheel_turns_left() {
        let mut drive = DifferentialDrive::new(0.25, None);
        drive.gains.right_speed = 1.1;
        let executed = drive.executed(MotorCommand::new(2.5, 0.0));
        assert!(executed.angular_rad_s > 0.0);
        assert_relative_eq!(executed.linear_m_s, 2.5 * 1.05, epsilon = 1e-12);
        assert_relative_eq!(executed.angular_rad_s, 2.5 * 0.1 / 0.25, epsilon = 1e-12);
    }

    #[test]
    fn noise_is_drawn_per_episode_from_the_seed() {
        let noise = Some(ActuationNoise {
            diameter_gain_sd: 0.1,
            speed_gain_sd: 0.05,
        });
        let mut a = DifferentialDrive::new(0.25, noise);
        let mut b = DifferentialDrive::new(0.25, noise);
        a.reset(&mut SeedTree::new(3).rng());
        b.reset(&mut SeedTree::new(3).rng());
        assert_eq!(a.gains(), b.gains());
        assert_ne!(a.gains(), WheelGains::IDEAL);
    }
}

#[cfg(test)]
mod properties {
    use super::*;
    use proptest::prelude::*;
    use std::f64::consts::PI;

    proptest! {
        /// One step moves exactly |v|·dt and keeps the heading in (−π, π].
        #[test]
        fn a_step_moves_v_dt_and_keeps_the_heading_in_range(
            x in -10.0f64..10.0, y in -10.0f64..10.0, h in -PI..PI, v in -3.0f64..3.0, w in -30.0f64..30.0
        ) {
            let p = Unicycle.apply(Pose::new(x, y, h), MotorCommand::new(v, w), 0.02);
            prop_assert!((p.distance_to(&nalgebra::Point2::new(x, y)) - v.abs() * 0.02).abs() < 1e-12);
            prop_assert!(p.heading_rad > -PI - 1e-12 && p.heading_rad <= PI + 1e-12);
        }

        /// Symmetric wheel gains scale speed and turn rate alike.
        #[test]
        fn equal_gains_scale_the_command(g in 0.5f64..1.5, v in -3.0f64..3.0, w in -30.0f64..30.0) {
            let mut d = DifferentialDrive::new(0.25, None);
            d.gains = WheelGains { left_diameter: g, right_diameter: g, left_speed: 1.0, right_speed: 1.0 };
            let e = d.executed(MotorCommand::new(v, w));
            prop_assert!((e.linear_m_s - g * v).abs() < 1e-9 && (e.angular_rad_s - g * w).abs() < 1e-9);
        }
    }
}
