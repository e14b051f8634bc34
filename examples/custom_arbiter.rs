//! An arbiter of your own: `utility`, big-brain style — every loop gets a score from the cues,
//! the highest score drives, and a bonus for the loop already driving keeps it from chattering
//! (hysteresis). It routes by loop name, so it works whatever the loops' order; it is checked
//! with the test kit's contract under the bat's loop names and flown through the bat's
//! registry like a built-in.
//!
//! ```text
//! cargo run --release --example custom_arbiter -- [EPISODES]
//! ```

use brooks::{Arbiter, ArbiterInput, BinauralEnvelope, Decision, Reasons, Rng, ScoreKind};
use brooks_arbiters::EchoRule;
use brooks_bat::battery::ForagingReport;
use brooks_bat::{experiments, ArbiterChoice, BankSpec, Bat, BatError};
use brooks_behaviors::EchoCues;
use brooks_worlds::outcome::ForagingRates;
use std::borrow::Cow;

/// Score added to the loop that drove at the previous step.
const STAY_BONUS: f64 = 0.2;

/// How much `loop_name` wants the body, in [0, 1], from the echo alone: a short first packet
/// (a pole's single glint) calls for approach, a long train (foliage) for avoid, the more
/// the nearer it is; silence leaves avoid (the search flight) in charge. Other loops score 0.
fn utility(loop_name: &str, cues: &EchoCues, percept: &BinauralEnvelope) -> f64 {
    if cues.is_silent() || cues.onset_bin >= 36.0 {
        return if loop_name == "avoid" { 0.5 } else { 0.0 };
    }
    let packet = EchoRule::packet_bins(percept, cues.onset_bin as usize) as f64;
    let shortness = ((8.0 - packet) / 6.0).clamp(0.0, 1.0);
    let nearness = (1.0 - cues.onset_distance_m / 3.5).clamp(0.0, 1.0);
    match loop_name {
        "avoid" => (1.0 - shortness) * nearness.max(0.5),
        "approach" => shortness,
        _ => 0.0,
    }
}

#[derive(Default)]
struct Utility;

impl Arbiter<BinauralEnvelope, EchoCues> for Utility {
    fn decide(&mut self, input: &ArbiterInput<'_, BinauralEnvelope, EchoCues>, _rng: &mut Rng) -> Decision {
        let scores: Vec<f64> = input
            .loop_names
            .iter()
            .enumerate()
            .map(|(i, name)| {
                utility(name, input.cues, input.percept) + if input.previous == Some(i) { STAY_BONUS } else { 0.0 }
            })
            .collect();
        // The first highest score wins; ties go to the earlier loop.
        let best = scores
            .iter()
            .enumerate()
            .fold(0, |best, (i, s)| if *s > scores[best] { i } else { best });
        Decision::select(best, Reasons::scores(ScoreKind::Utilities, scores))
    }
    fn name(&self) -> Cow<'static, str> {
        Cow::Borrowed("utility")
    }
    fn accepts(&self, loop_names: &[Cow<'static, str>]) -> Result<(), String> {
        if loop_names.is_empty() {
            return Err("needs at least one loop".into());
        }
        Ok(())
    }
}

fn fly(episodes: u64) -> Result<ForagingReport, BatError> {
    let mut bat = Bat::reference()?;
    bat.arbiters
        .register(
            "utility",
            "highest cue utility drives, with a bonus for staying",
            |_, _| Ok(Box::new(Utility)),
        )
        .map_err(|e| BatError::Invalid(e.to_string()))?;
    let spec = experiments::embedded("box-maze")?;
    let bank = BankSpec::Procedural.open(&bat.catalog.classes, 1)?;
    let choice = ArbiterChoice::new(&bat.arbiters, Some("utility"), None)?;
    bat.battery(&spec, bank, &choice, &bat.battery_config(&spec, episodes, 1))
}

fn main() -> Result<(), BatError> {
    let episodes = std::env::args().nth(1).and_then(|n| n.parse().ok()).unwrap_or(20);
    let report = fly(episodes)?;
    let r = report.rates();
    println!("box-maze with the utility arbiter: {episodes} episodes");
    println!(
        "  success {:5.1} % (relaxed {:5.1} %)   collision {:5.1} %",
        100.0 * r.success,
        100.0 * r.relaxed_success,
        100.0 * r.collision
    );
    for (name, share) in report.loop_shares() {
        println!("  {name:>8} drove {:5.1} % of the steps", 100.0 * share);
    }
    Ok(())
}

#[test]
fn utility_passes_the_arbiter_contract_with_the_bats_loop_names() {
    use brooks::testkit::{arbiter_sequences, binaural_envelope, check_arbiter, cue_frame, ContractConfig};
    let frames = || cue_frame::<EchoCues>(vec![(0.0, 49.0), (0.04, 3.51), (-12.0, 12.0), (0.0, 4.0), (0.0, 4.0)]);
    for names in [
        &["avoid", "approach"][..],
        &["approach", "avoid"],
        &["avoid", "approach", "cast"],
    ] {
        check_arbiter(
            || Utility,
            arbiter_sequences(binaural_envelope(50, 0.13, 1.5), frames(), names),
            ContractConfig::default(),
        )
        .unwrap();
    }
}

#[test]
fn the_loop_already_driving_keeps_the_body_within_the_bonus() {
    use brooks::{MotorCommand, SeedTree};
    // A packet of 5 bins at 1.05 m: approach scores 0.5, avoid 0.5 · 0.7 = 0.35; of 6 bins,
    // approach 0.33, avoid 0.47: within the bonus either way.
    let decide_with = |packet: usize, previous| {
        let mut percept = BinauralEnvelope::zeros(50);
        percept.left[20..20 + packet].fill(1.0);
        let cues = EchoCues {
            onset_bin: 20.0,
            onset_distance_m: 1.05,
            iid_db: 0.0,
            window_left: 1.0,
            window_right: 1.0,
            silent: 0.0,
        };
        let names = [Cow::Borrowed("avoid"), Cow::Borrowed("approach")];
        let proposals = [MotorCommand::new(1.0, 0.0); 2];
        let input = ArbiterInput {
            step: 7,
            percept: &percept,
            cues: &cues,
            proposals: &proposals,
            loop_names: &names,
            previous,
            truth: None,
        };
        Utility.decide(&input, &mut SeedTree::new(1).rng()).selected()
    };
    assert_eq!(decide_with(5, None), Some(1), "a short packet calls for approach");
    assert_eq!(decide_with(6, None), Some(0), "a longer one for avoid");
    assert_eq!(
        decide_with(6, Some(1)),
        Some(1),
        "approach keeps the body: 0.33 + bonus > 0.47"
    );
    assert_eq!(decide_with(5, Some(0)), Some(0), "avoid keeps it: 0.35 + bonus > 0.5");
}

#[test]
fn the_bat_flies_the_registered_arbiter() {
    let report = fly(4).unwrap();
    assert_eq!(report.episodes.len(), 4);
    // It finds food (88 % strict success over 50 episodes), handing the body to approach.
    assert!(report.rates().success > 0.0, "{:?}", report.rates());
    assert!(report.loop_shares()[1].1 > 0.05, "{:?}", report.loop_shares());
    assert!(report
        .episodes
        .iter()
        .all(|e| e.scores_at(0).is_some_and(|s| s.len() == 2)));
}
