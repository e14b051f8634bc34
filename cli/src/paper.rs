//! The paper's reported numbers (REFERENCE_MODEL §6–§7; Nguyen & Vanderelst, SSCI 2022,
//! Figs. 7–10), keyed as Brooks reports its own, in fractions.

use std::collections::BTreeMap;

/// The outcome rates the paper reports for a battery (`None` for the heat map, which keeps
/// successes only and reports no rates).
pub fn rates(battery: &str) -> Option<BTreeMap<&'static str, f64>> {
    let table: &[(&str, f64)] = match battery {
        "box-maze" => &[
            ("success", 0.946),
            ("collision", 0.0),
            ("miss", 0.043),
            ("bail", 0.003),
            ("wrong_way", 0.008),
        ],
        "donut-maze" => &[
            ("success", 0.929),
            ("collision", 0.0),
            ("miss", 0.064),
            ("bail", 0.005),
            ("wrong_way", 0.002),
        ],
        "trap-box" => &[
            ("collision", 0.180),
            ("collision_accidental", 0.171),
            ("collision_intentional", 0.009),
            ("miss", 0.067),
            ("bail", 0.748),
            ("wrong_way", 0.005),
        ],
        "trap-donut" => &[
            ("collision", 0.155),
            ("collision_accidental", 0.151),
            ("collision_intentional", 0.004),
            ("miss", 0.073),
            ("bail", 0.770),
            ("wrong_way", 0.002),
        ],
        "actuator-noise" => &[
            ("success", 0.737),
            ("collision", 0.043),
            ("miss", 0.129),
            ("bail", 0.085),
            ("wrong_way", 0.006),
        ],
        _ => return None,
    };
    Some(table.iter().copied().collect())
}

/// Approach loop active in the first 100 steps (an empty tunnel) and in the last 20 steps
/// of successful episodes (paper §IV).
pub const APPROACH_FIRST_100: f64 = 0.23;
pub const APPROACH_LAST_20: f64 = 0.65;

/// Training: the early stop fired at 930,000 iterations with an average return of 15.8.
pub const EARLY_STOP_ITERATION: u64 = 930_000;
pub const EARLY_STOP_RETURN: f64 = 15.8;

/// Learning-curve anchors of the reference run (notebook log): (iteration, average return).
pub const LEARNING_CURVE: [(u64, f64); 12] = [
    (10_000, 1.4),
    (50_000, 2.0),
    (300_000, 2.0),
    (310_000, 5.0),
    (350_000, 10.0),
    (500_000, 5.6),
    (600_000, 7.6),
    (690_000, -1.4),
    (800_000, 6.6),
    (850_000, 14.0),
    (910_000, 14.4),
    (930_000, 15.8),
];
