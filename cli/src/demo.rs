//! `brooks demo`: the bat's avoid and approach loops on the toy corridor, under a fixed, a
//! random and a subsumption arbiter.

use brooks::{
    run_episode, Agent, Arbiter, ArbiterInput, BinauralEnvelope, BoxedBehavior, EpisodeRules, Event, NoTrace, SeedTree,
};
use brooks_arbiters::{Fixed, Layer, Priority, RandomChoice};
use brooks_behaviors::{Approach, Avoid, EchoCueExtractor, EchoCues};
use brooks_worlds::toy::{IdealEar, ToySpec, ToyWorld};
use serde::Serialize;
use std::collections::BTreeMap;

#[derive(clap::Args)]
pub struct DemoArgs {
    /// Episodes per arbiter.
    #[arg(long, default_value_t = 50)]
    episodes: u64,
    /// Seed of the run; every episode's streams derive from it.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Print one JSON object as the last line of stdout.
    #[arg(long)]
    json: bool,
}

type BatArbiter = Box<dyn Arbiter<BinauralEnvelope, EchoCues> + Send>;
/// An arbiter of the demo, from the names of the loop that steers away and the one that
/// steers toward the food.
type MakeArbiter = fn(&str, &str) -> BatArbiter;

/// The bat's two loops, and their names (the first steers away, the second toward).
fn loops() -> (Vec<BoxedBehavior<EchoCues>>, String, String) {
    let loops: Vec<BoxedBehavior<EchoCues>> = vec![Box::new(Avoid), Box::new(Approach)];
    let (away, toward) = (loops[0].name().into_owned(), loops[1].name().into_owned());
    (loops, away, toward)
}

fn subsumption(away: &str, toward: &str) -> BatArbiter {
    Box::new(Priority::new(
        vec![
            Layer::new(
                "obstacle-near",
                away.to_string(),
                |i: &ArbiterInput<'_, BinauralEnvelope, EchoCues>| {
                    i.cues.onset_distance_m <= 0.5 && i.cues.window_left + i.cues.window_right > 2.0
                },
            ),
            Layer::new(
                "isolated-packet",
                toward.to_string(),
                |i: &ArbiterInput<'_, BinauralEnvelope, EchoCues>| {
                    // In the toy world food is a one-bin bump, a plant a three-bin one.
                    let k = i.cues.onset_bin as usize;
                    let quiet = |e: &[f64]| e.get(k + 1..k + 3).is_some_and(|w| w.iter().all(|v| *v == 0.0));
                    k < 49 && quiet(&i.percept.left) && quiet(&i.percept.right)
                },
            ),
        ],
        away.to_string(),
    ))
}

#[derive(Serialize, Default)]
struct Rates {
    capture: f64,
    collision: f64,
    time_limit: f64,
}

pub fn run(args: &DemoArgs) -> Result<(), Box<dyn std::error::Error>> {
    let arbiters: Vec<(&str, MakeArbiter)> = vec![
        ("fixed:avoid", |away, _| Box::new(Fixed::new(away.to_string()))),
        ("random", |_, _| Box::new(RandomChoice)),
        ("priority", subsumption),
    ];
    let mut table = BTreeMap::new();
    let root = SeedTree::new(args.seed);
    for (name, make) in arbiters {
        let (loops, away, toward) = loops();
        let arbiter = make(&away, &toward);
        let mut agent = Agent::new(IdealEar, EchoCueExtractor::default(), loops, arbiter, ToySpec::STEP_S)?;
        let mut world = ToyWorld::new(ToySpec::corridor());
        let mut rates = Rates::default();
        for e in 0..args.episodes {
            let s = run_episode(
                &mut agent,
                &mut world,
                e,
                root.child("episode").index(e),
                &EpisodeRules::capped(1000),
                "demo",
                &mut NoTrace,
            )?;
            match s.last_info.event {
                Event::Capture { .. } => rates.capture += 1.0,
                Event::Collision { .. } => rates.collision += 1.0,
                _ => rates.time_limit += 1.0,
            }
        }
        let n = args.episodes.max(1) as f64;
        rates.capture /= n;
        rates.collision /= n;
        rates.time_limit /= n;
        println!(
            "{name:>12}: capture {:5.1} %  collision {:5.1} %  time limit {:5.1} %",
            100.0 * rates.capture,
            100.0 * rates.collision,
            100.0 * rates.time_limit
        );
        table.insert(name, rates);
    }
    if args.json {
        println!(
            "{}",
            serde_json::json!({ "world": "toy-corridor", "episodes": args.episodes, "rates": table })
        );
    }
    Ok(())
}
