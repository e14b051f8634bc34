//! Motor commands in SI units and the bounds a loop declares for them.

use serde::{Deserialize, Serialize};

/// What a sensorimotor loop asks of the body for one step: a forward speed and a turn rate.
/// Positive `angular_rad_s` turns left (counter-clockwise).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MotorCommand {
    pub linear_m_s: f64,
    pub angular_rad_s: f64,
}

impl MotorCommand {
    pub const STOP: Self = Self {
        linear_m_s: 0.0,
        angular_rad_s: 0.0,
    };

    pub const fn new(linear_m_s: f64, angular_rad_s: f64) -> Self {
        Self {
            linear_m_s,
            angular_rad_s,
        }
    }

    pub fn is_finite(&self) -> bool {
        self.linear_m_s.is_finite() && self.angular_rad_s.is_finite()
    }
}

/// The range a loop promises its commands stay in. The test kit's contract checks hold a
/// loop to it; arbiters that fuse commands may use it to normalise.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CommandBounds {
    pub linear_m_s: (f64, f64),
    pub angular_rad_s: (f64, f64),
}

impl CommandBounds {
    /// No promise beyond finiteness.
    pub const UNBOUNDED: Self = Self {
        linear_m_s: (f64::NEG_INFINITY, f64::INFINITY),
        angular_rad_s: (f64::NEG_INFINITY, f64::INFINITY),
    };

    pub fn contains(&self, command: &MotorCommand) -> bool {
        command.is_finite()
            && (self.linear_m_s.0..=self.linear_m_s.1).contains(&command.linear_m_s)
            && (self.angular_rad_s.0..=self.angular_rad_s.1).contains(&command.angular_rad_s)
    }
}

impl Default for CommandBounds {
    fn default() -> Self {
        Self::UNBOUNDED
    }
}
