//! A battery from code: load one of the paper's experiments, assemble the reference bat with an
//! arbiter chosen by name, fly a few episodes on all cores and read typed rates.
//!
//! ```text
//! cargo run --release --example battery_from_code -- [ARBITER] [EPISODES]
//! ```
//!
//! `ARBITER` is any registered name (`sen`, `rule`, `oracle`, `priority`, `fixed:avoid`,
//! `random`); the SEN flies the committed default policy.

use brooks_bat::battery::ForagingReport;
use brooks_bat::{experiments, ArbiterChoice, BankSpec, Bat, BatError};
use brooks_worlds::outcome::ForagingRates;

/// `episodes` episodes of the box maze with `arbiter`, from seed 1.
fn box_maze(arbiter: &str, episodes: u64) -> Result<ForagingReport, BatError> {
    let bat = Bat::reference()?;
    let spec = experiments::embedded("box-maze")?;
    let bank = BankSpec::Procedural.open(&bat.catalog.classes, 1)?;
    let choice = ArbiterChoice::new(&bat.arbiters, Some(arbiter), None)?;
    bat.battery(&spec, bank, &choice, &bat.battery_config(&spec, episodes, 1))
}

fn main() -> Result<(), BatError> {
    let mut args = std::env::args().skip(1);
    let arbiter = args.next().unwrap_or_else(|| "sen".into());
    let episodes = args.next().and_then(|n| n.parse().ok()).unwrap_or(20);
    let report = box_maze(&arbiter, episodes)?;
    let rates = report.rates();
    println!("box-maze, {episodes} episodes, arbiter {arbiter}");
    println!(
        "  success {:5.1} % (relaxed {:5.1} %)   collision {:5.1} %   miss {:5.1} %",
        100.0 * rates.success,
        100.0 * rates.relaxed_success,
        100.0 * rates.collision,
        100.0 * rates.miss
    );
    for (name, share) in report.loop_shares() {
        println!("  {name} drove {:5.1} % of the steps", 100.0 * share);
    }
    Ok(())
}

#[test]
fn the_sen_flies_a_short_battery_and_its_rates_add_up() {
    let report = box_maze("sen", 6).unwrap();
    assert_eq!(report.episodes.len(), 6);
    let r = report.rates();
    // The exclusive labels of the foraging protocol cover every episode.
    let sum = r.success + r.collision + r.miss + r.bail + r.wrong_way;
    assert!((sum - 1.0).abs() < 1e-12, "{r:?}");
    let shares = report.loop_shares();
    assert_eq!(
        shares.iter().map(|(n, _)| n.as_str()).collect::<Vec<_>>(),
        ["avoid", "approach"]
    );
    assert!((shares.iter().map(|(_, s)| s).sum::<f64>() - 1.0).abs() < 1e-12);
    // Same seed, same episodes: the battery is deterministic.
    let again = box_maze("sen", 6).unwrap();
    assert_eq!(again.rates(), r);
}
