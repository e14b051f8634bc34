//! Units and the one conversion between the paper's per-step units and SI.
//!
//! The reference code moves the bat in metres *per step* and turns it in degrees *per
//! step* at a call rate of 50 Hz (docs/reference-model.md §4). Brooks computes and stores SI units
//! (m/s, rad/s, s) everywhere; the functions here are the only place where the per-step
//! units are converted, so that a loop written in the paper's units converts once, at its
//! output.

/// Seconds per step for a given call rate.
pub fn step_seconds(call_rate_hz: f64) -> f64 {
    1.0 / call_rate_hz
}

/// A speed in metres per step at `call_rate_hz` → metres per second.
pub fn m_per_step_to_m_s(m_per_step: f64, call_rate_hz: f64) -> f64 {
    m_per_step * call_rate_hz
}

/// A turn in degrees per step at `call_rate_hz` → radians per second.
pub fn deg_per_step_to_rad_s(deg_per_step: f64, call_rate_hz: f64) -> f64 {
    deg_per_step.to_radians() * call_rate_hz
}

/// Metres per second → metres per step (the inverse of [`m_per_step_to_m_s`]).
pub fn m_s_to_m_per_step(m_s: f64, call_rate_hz: f64) -> f64 {
    m_s / call_rate_hz
}

/// Radians per second → degrees per step (the inverse of [`deg_per_step_to_rad_s`]).
pub fn rad_s_to_deg_per_step(rad_s: f64, call_rate_hz: f64) -> f64 {
    (rad_s / call_rate_hz).to_degrees()
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn paper_speeds_convert_to_si() {
        // 0.05 m/step at 50 Hz is the bat's cruise speed of 2.5 m/s (§4.1).
        assert_relative_eq!(m_per_step_to_m_s(0.05, 50.0), 2.5);
        // 20 deg/step is the approach loop's cap of 1000 deg/s (§4.2).
        assert_relative_eq!(deg_per_step_to_rad_s(20.0, 50.0), 1000f64.to_radians());
        assert_relative_eq!(step_seconds(50.0), 0.02);
    }

    #[test]
    fn conversions_round_trip() {
        for x in [-29.5, -1.0, 0.0, 0.001, 5.0, 20.0] {
            assert_relative_eq!(
                rad_s_to_deg_per_step(deg_per_step_to_rad_s(x, 50.0), 50.0),
                x,
                epsilon = 1e-12
            );
            assert_relative_eq!(m_s_to_m_per_step(m_per_step_to_m_s(x, 50.0), 50.0), x, epsilon = 1e-12);
        }
    }
}
