//! Every non-learned arbiter through the test kit's contracts.

use brooks::testkit::{
    arbiter_sequences, binaural_envelope, check_arbiter, check_subsumption, cue_frame, ArbiterSequence, ContractConfig,
};
use brooks::{Arbiter, ArbiterInput, BinauralEnvelope, Choice, MotorCommand, SeedTree};
use brooks_arbiters::{
    Comparison, EchoRule, EchoRuleConfig, Fixed, Fusion, Layer, Oracle, OracleConfig, Priority, RandomChoice, Rule,
    Threshold, ThresholdSpec,
};
use brooks_behaviors::EchoCues;
use proptest::strategy::Strategy;
use std::borrow::Cow;

type P = BinauralEnvelope;
type F = EchoCues;

/// Sequences of inputs for loops with these names (the checks feed decisions back as the
/// previous driver, so routing by name and any hysteresis are exercised).
fn cases(loops: &[&str]) -> impl Strategy<Value = ArbiterSequence<P, F>> {
    arbiter_sequences(
        binaural_envelope(50, 0.13, 1.5),
        cue_frame::<F>(vec![
            (0.0, 49.0),
            (0.04, 3.51),
            (-12.0, 12.0),
            (0.0, 4.0),
            (0.0, 4.0),
            (0.0, 1.0),
        ]),
        loops,
    )
}

/// The bat's loops, in their order and reversed, and with a third: the contracts hold under
/// each, and `arbiters_that_route_by_name_pick_the_same_loop_in_any_order` checks the routing.
const BAT: &[&str] = &["avoid", "approach"];
const REVERSED: &[&str] = &["approach", "avoid"];
const THREE: &[&str] = &["avoid", "approach", "dock"];

fn bat_priority() -> Priority<P, F> {
    Priority::new(
        vec![
            Layer::new("obstacle-near", "avoid", |i: &ArbiterInput<'_, P, F>| {
                i.cues.onset_distance_m <= 0.5
            }),
            Layer::new("target-ahead", "dock", |i: &ArbiterInput<'_, P, F>| {
                i.cues.iid_db.abs() < 1.0
            }),
            Layer::new("anything-heard", "approach", |i: &ArbiterInput<'_, P, F>| {
                i.cues.silent == 0.0
            }),
        ],
        "avoid",
    )
}

#[test]
fn baselines_satisfy_the_arbiter_contract() {
    let config = ContractConfig::default();
    check_arbiter(|| Fixed::new("approach"), cases(BAT), config).unwrap();
    check_arbiter(|| Fixed::new("approach"), cases(REVERSED), config).unwrap();
    check_arbiter(|| RandomChoice, cases(THREE), config).unwrap();
    // The bat's echo-only rule and oracle keep the contract in any order of the loops.
    for loops in [BAT, REVERSED, THREE] {
        check_arbiter(
            || EchoRule::new(EchoRuleConfig::default(), "avoid", "approach"),
            cases(loops),
            config,
        )
        .unwrap();
        check_arbiter(
            || Oracle::new(OracleConfig::default(), "avoid", "approach"),
            cases(loops),
            config,
        )
        .unwrap();
    }
}

#[test]
fn rules_satisfy_the_arbiter_contract() {
    let spec = ThresholdSpec {
        name: "near-avoid".into(),
        thresholds: vec![Threshold {
            cue: "onset_distance_m".into(),
            when: Comparison::Below,
            value: 0.6,
            then: 0,
        }],
        otherwise: 1,
    };
    check_arbiter(
        || Rule::<P, F>::thresholds(spec.clone()).unwrap(),
        cases(BAT),
        ContractConfig::default(),
    )
    .unwrap();
    check_arbiter(
        || {
            Rule::<P, F>::from_fn("left-louder", 2, |i| {
                ((i.cues.iid_db > 0.0) as usize, Cow::Borrowed("iid"))
            })
        },
        cases(BAT),
        ContractConfig::default(),
    )
    .unwrap();
}

#[test]
fn priority_satisfies_the_arbiter_and_subsumption_contracts() {
    check_arbiter(bat_priority, cases(THREE), ContractConfig::default()).unwrap();
    check_subsumption(bat_priority, cases(THREE), ContractConfig::default()).unwrap();
}

#[test]
fn fusion_satisfies_the_arbiter_contract() {
    let make = || {
        Fusion::<P, F>::new(vec![
            Box::new(|i: &ArbiterInput<'_, P, F>| 1.0 / i.cues.onset_distance_m.max(0.04)),
            Box::new(|i: &ArbiterInput<'_, P, F>| i.cues.window_left + i.cues.window_right),
        ])
    };
    check_arbiter(make, cases(BAT), ContractConfig::default()).unwrap();
}

#[test]
fn a_threshold_on_an_unknown_cue_is_refused() {
    let spec = ThresholdSpec {
        name: "typo".into(),
        thresholds: vec![Threshold {
            cue: "onset_m".into(),
            when: Comparison::Below,
            value: 0.6,
            then: 0,
        }],
        otherwise: 1,
    };
    let err = Rule::<P, F>::thresholds(spec)
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(err.contains("onset_m") && err.contains("onset_distance_m"), "{err}");
}

#[test]
fn priority_falls_back_to_the_default_and_reports_layer_activity() {
    let mut p = bat_priority();
    let names: Vec<Cow<'static, str>> = THREE.iter().map(|n| Cow::Borrowed(*n)).collect();
    let percept = BinauralEnvelope::zeros(50);
    let cues = EchoCues {
        onset_distance_m: 3.51,
        iid_db: 5.0,
        silent: 1.0,
        ..EchoCues::default()
    };
    let proposals = [MotorCommand::STOP; 3];
    let input = ArbiterInput {
        step: 0,
        percept: &percept,
        cues: &cues,
        proposals: &proposals,
        loop_names: &names,
        previous: None,
        truth: None,
    };
    let d = p.decide(&input, &mut SeedTree::new(0).rng());
    assert_eq!(d.choice, Choice::Select(0));
    assert_eq!(d.reasons.rule.as_deref(), Some("default"));
    assert_eq!(d.reasons.scores.as_slice(), &[0.0, 0.0, 0.0]);
}

/// A constructor of a fresh arbiter.
type MakeArbiter = Box<dyn Fn() -> Box<dyn Arbiter<P, F>>>;

/// The name of the loop an arbiter selects for one input under the given loop names.
fn selected_name(arbiter: &mut dyn Arbiter<P, F>, percept: &P, cues: &F, names: &[&str]) -> Option<String> {
    let names: Vec<Cow<'static, str>> = names.iter().map(|n| Cow::Owned(n.to_string())).collect();
    let proposals = vec![MotorCommand::new(1.0, 0.0); names.len()];
    let input = ArbiterInput {
        step: 3,
        percept,
        cues,
        proposals: &proposals,
        loop_names: &names,
        previous: None,
        truth: None,
    };
    match arbiter.decide(&input, &mut SeedTree::new(1).rng()).choice {
        Choice::Select(i) => names.get(i).map(|n| n.to_string()),
        Choice::Fuse(_) => None,
    }
}

proptest::proptest! {
    /// Routing by name: on the same input, an arbiter picks the same loop, by name, whatever
    /// the order of the loops (and with a loop it does not use added).
    #[test]
    fn arbiters_that_route_by_name_pick_the_same_loop_in_any_order(
        percept in binaural_envelope(50, 0.13, 1.5),
        cues in cue_frame::<F>(vec![(0.0, 49.0), (0.04, 3.51), (-12.0, 12.0), (0.0, 4.0), (0.0, 4.0), (0.0, 1.0)]),
    ) {
        let makers: Vec<(&str, MakeArbiter)> = vec![
            ("fixed", Box::new(|| Box::new(Fixed::new("approach")))),
            ("rule", Box::new(|| Box::new(EchoRule::new(EchoRuleConfig::default(), "avoid", "approach")))),
            ("oracle", Box::new(|| Box::new(Oracle::new(OracleConfig::default(), "avoid", "approach")))),
        ];
        for (what, make) in &makers {
            let reference = selected_name(&mut *make(), &percept, &cues, BAT);
            proptest::prop_assert!(reference.is_some(), "{}", what);
            for names in [REVERSED, THREE] {
                let other = selected_name(&mut *make(), &percept, &cues, names);
                proptest::prop_assert_eq!(&other, &reference, "{} under {:?}", what, names);
            }
        }
        // The subsumption arbiter's layers name three loops: compare two orders of those.
        let three = selected_name(&mut bat_priority(), &percept, &cues, THREE);
        let shuffled = selected_name(&mut bat_priority(), &percept, &cues, &["dock", "avoid", "approach"]);
        proptest::prop_assert_eq!(three, shuffled);
    }
}

/// A utility arbiter over the bat's cues, with a third loop scored from the IID.
fn bat_utility() -> brooks_arbiters::Utility<P, F> {
    brooks_arbiters::Utility::new(0.1)
        .unwrap()
        .score("avoid", |i: &ArbiterInput<'_, P, F>| {
            1.0 - i.cues.onset_distance_m / 3.5
        })
        .score("approach", |i: &ArbiterInput<'_, P, F>| i.cues.onset_distance_m / 3.5)
        .score("dock", |i: &ArbiterInput<'_, P, F>| 1.0 - i.cues.iid_db.abs() / 12.0)
}

#[test]
fn the_utility_arbiter_satisfies_the_arbiter_contract() {
    let config = ContractConfig::default();
    check_arbiter(bat_utility, cases(THREE), config).unwrap();
    let two = || {
        brooks_arbiters::Utility::new(0.1)
            .unwrap()
            .score("avoid", |i: &ArbiterInput<'_, P, F>| {
                1.0 - i.cues.onset_distance_m / 3.5
            })
            .score("approach", |i: &ArbiterInput<'_, P, F>| i.cues.onset_distance_m / 3.5)
    };
    for loops in [BAT, REVERSED] {
        check_arbiter(two, cases(loops), config).unwrap();
    }
    let names: Vec<Cow<'static, str>> = BAT.iter().map(|n| Cow::Borrowed(*n)).collect();
    assert!(bat_utility().accepts(&names).unwrap_err().contains("dock"));
}
