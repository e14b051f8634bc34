//! A loop of your own, flown by the reference bat beside its two: `cast`, the zig-zag search
//! flight bats and moths fly when nothing is heard. The crate registers it in the bat's loop
//! registry under a name, names it in the experiment's `[agent] loops`, and builds a
//! subsumption arbiter (the library's `Priority`) that routes by loop name:
//! obstacle near → `avoid`, food-like echo → `approach`, silence → `cast`, else `avoid`.
//! No file of the library is edited.
//!
//! ```text
//! cargo run --release --example custom_loop -- [EPISODES]
//! ```

use brooks::{ArbiterInput, Behavior, BehaviorContext, BinauralEnvelope, CommandBounds, MotorCommand};
use brooks_arbiters::{EchoRule, Layer, Priority};
use brooks_bat::battery::ForagingReport;
use brooks_bat::{experiments, ArbiterChoice, BankSpec, Bat, BatError};
use brooks_behaviors::EchoCues;
use brooks_worlds::outcome::ForagingRates;
use std::borrow::Cow;

/// Fly at `SPEED_M_S`, turning at `TURN_RAD_S` to one side and then the other, a leg every
/// `LEG_S` seconds: a sweep of the sonar beam over the space ahead. The leg timer runs on
/// `ctx.dt_s`, so the loop flies the same path at any call rate.
#[derive(Default)]
struct Cast {
    leg_elapsed_s: f64,
    turning_left: bool,
}

const SPEED_M_S: f64 = 1.5;
const TURN_RAD_S: f64 = 2.0;
const LEG_S: f64 = 0.4;

impl Behavior<EchoCues> for Cast {
    fn propose(&mut self, _cues: &EchoCues, ctx: &mut BehaviorContext<'_>) -> MotorCommand {
        self.leg_elapsed_s += ctx.dt_s;
        if self.leg_elapsed_s >= LEG_S {
            self.leg_elapsed_s -= LEG_S;
            self.turning_left = !self.turning_left;
        }
        let w = if self.turning_left { TURN_RAD_S } else { -TURN_RAD_S };
        MotorCommand::new(SPEED_M_S, w)
    }
    fn name(&self) -> Cow<'static, str> {
        Cow::Borrowed("cast")
    }
    fn bounds(&self) -> CommandBounds {
        CommandBounds {
            linear_m_s: (SPEED_M_S, SPEED_M_S),
            angular_rad_s: (-TURN_RAD_S, TURN_RAD_S),
        }
    }
    fn reset(&mut self) {
        *self = Self::default();
    }
}

type Input<'a> = ArbiterInput<'a, BinauralEnvelope, EchoCues>;

/// The bat with `cast` registered, and the `cast-priority` arbiter.
fn bat_with_cast() -> Result<Bat, BatError> {
    let mut bat = Bat::reference()?;
    let invalid = |e: brooks::registry::RegistryError| BatError::Invalid(e.to_string());
    bat.loops
        .register("cast", "zig-zag search flight when nothing is heard", |_, _| {
            Ok(Box::new(Cast::default()))
        })
        .map_err(invalid)?;
    bat.arbiters
        .register(
            "cast-priority",
            "near obstacle → avoid, food-like echo → approach, silence → cast",
            |_, _| {
                // A pole's echo: one short packet (the rule arbiter's test, §6 of the docs).
                let food_like = |i: &Input<'_>| {
                    let onset = i.cues.onset_bin;
                    let packet = EchoRule::packet_bins(i.percept, onset as usize);
                    !i.cues.is_silent() && onset < 36.0 && (1..=4).contains(&packet)
                };
                Ok(Box::new(Priority::new(
                    vec![
                        Layer::new("obstacle-near", "avoid", |i: &Input<'_>| {
                            !i.cues.is_silent() && i.cues.onset_distance_m <= 0.5
                        }),
                        Layer::new("food-like-echo", "approach", food_like),
                        Layer::new("silence", "cast", |i: &Input<'_>| i.cues.is_silent()),
                    ],
                    "avoid",
                )))
            },
        )
        .map_err(invalid)?;
    Ok(bat)
}

/// The box maze flown with three loops.
fn fly(episodes: u64) -> Result<ForagingReport, BatError> {
    let bat = bat_with_cast()?;
    let mut spec = experiments::embedded("box-maze")?;
    spec.agent.loops = vec!["avoid".into(), "approach".into(), "cast".into()];
    let bank = BankSpec::Procedural.open(&bat.catalog.classes, 1)?;
    let choice = ArbiterChoice::new(&bat.arbiters, Some("cast-priority"), None)?;
    bat.battery(&spec, bank, &choice, &bat.battery_config(&spec, episodes, 1))
}

fn main() -> Result<(), BatError> {
    let episodes = std::env::args().nth(1).and_then(|n| n.parse().ok()).unwrap_or(20);
    let report = fly(episodes)?;
    let r = report.rates();
    println!("box-maze with avoid, approach and cast: {episodes} episodes");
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
fn cast_passes_the_behavior_contract() {
    use brooks::testkit::{check_behavior, cue_frame, ContractConfig};
    let frames = cue_frame::<EchoCues>(vec![(0.0, 49.0), (0.04, 3.51), (-12.0, 12.0), (0.0, 4.0), (0.0, 4.0)]);
    check_behavior(Cast::default, frames, ContractConfig::default()).unwrap();
}

#[test]
fn the_bat_flies_three_loops_and_cast_drives() {
    let report = fly(4).unwrap();
    let shares = report.loop_shares();
    let names: Vec<&str> = shares.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["avoid", "approach", "cast"]);
    let cast = shares[2].1;
    assert!(cast > 0.0, "the cast loop never drove: {shares:?}");
    // Every step of every episode is scored for all three loops (Layer activity).
    assert!(report
        .episodes
        .iter()
        .all(|e| e.scores_at(0).is_some_and(|s| s.len() == 3)));
}
