//! Outcome labels of the test protocols (docs/reference-model.md §5.8; notebooks
//! `Analyze_1000_eps_of_donut.ipynb` and `Analyze_1000_eps_of_SOMETHING.ipynb`).
//!
//! Labels are computed from the *recorded* track — the state before each action, as the
//! reference logs hold it (the final pose is not recorded) — and from how the episode ended.
//!
//! Two countings of success. *Strict* success is the test script's own (`run_1000_episodes.py`:
//! food hit with |azimuth| ≤ 45°). The rates the paper reports are not that: the notebook that
//! prints them (`Analyze_1000_eps_of_donut.ipynb`) loads result files amended by hand, where a
//! list of "unregistered_success" episodes (26 in the box maze, 48 in the donut) had their
//! score set to 1. The cell before the list counts the episodes whose return is 2, the food
//! reward: our reading is that the list holds the episodes the environment rewarded — a food
//! contact within the training env's capture cone (≤ 80°, `bat_snake_env.py`) — but the
//! script did not count because the contact was wider than 45°. *Relaxed* success is that
//! count: strict success, or a food contact within `relaxed_cone_deg`. (The rule "distance
//! < 0.4 m and |azimuth| < 45°" that appears in those cells only cuts the amended episodes'
//! records short; it selects nothing, and on a recorded track it can never hold: every
//! recorded pose after the first is one the contact test saw, and with the food's contact
//! radius of 0.4 m a pose that near the food is a contact, which ends a test episode.)

use brooks::battery::{BatteryReport, EpisodeOutcome};
use brooks::spec::{Validate, Validator};
use brooks::Pose;
use serde::{Deserialize, Serialize};

/// The label of one episode.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Label {
    /// Food contact with |azimuth| ≤ the success cone (45°).
    Success,
    /// Ended (boundary, time limit, wide contact) on the far side ([`Sides`]).
    Miss,
    /// Came close to the target, facing it, and turned away.
    Bail,
    /// Ended on the near side ([`Sides`]).
    WrongWay,
    /// A plant was hit while the target was outside the collision cone.
    CollisionAccidental,
    /// A plant was hit while the target was inside the collision cone (for traps: flew into it).
    CollisionIntentional,
}

impl Label {
    pub const ALL: [Label; 6] = [
        Label::Success,
        Label::Miss,
        Label::Bail,
        Label::WrongWay,
        Label::CollisionAccidental,
        Label::CollisionIntentional,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Label::Success => "success",
            Label::Miss => "miss",
            Label::Bail => "bail",
            Label::WrongWay => "wrong_way",
            Label::CollisionAccidental => "collision_accidental",
            Label::CollisionIntentional => "collision_intentional",
        }
    }
}

/// One recorded step: the pose before the action and the target seen from it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrackSample {
    pub pose: Pose,
    pub target_distance_m: f64,
    /// Signed azimuth of the target, degrees (only |az| is used).
    pub target_azimuth_deg: f64,
}

/// How the episode ended.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Ending {
    /// The body touched the food; `azimuth_deg` is the food's azimuth at contact.
    FoodContact { azimuth_deg: f64 },
    /// The body touched a plant (for trap protocols the trap is a plant).
    Collision,
    /// A test boundary, the time limit, or any other end.
    Other,
}

/// Which side of its flight an episode that ended with no food nor collision ended on: the
/// far side is `miss` (it got somewhere and missed), the near side `wrong_way`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Sides {
    /// The paper's rule (§5.8): the far side is a last recorded y > 0. In the box and the
    /// donut, where every start is in the south tunnel, that is "out of the start tunnel";
    /// in another arena it means nothing.
    Y,
    /// By the target: the far side is a last recorded target distance below the first (the
    /// episode ended nearer the target than it began); without a target, the near side.
    Target,
}

/// The thresholds of a protocol.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LabelRules {
    /// The target is a trap (no success; collision intent is judged against it).
    #[serde(default)]
    pub trap: bool,
    pub success_cone_deg: f64,
    /// Bail: at any recorded step the target was nearer than this …
    pub bail_distance_m: f64,
    /// … and within this |azimuth| (maze tests 0.5 m / 10°, trap tests 1.5 m / 30°).
    pub bail_cone_deg: f64,
    /// A collision is intentional when the target's |azimuth| at the last recorded pose is
    /// below this (45°).
    pub intentional_cone_deg: f64,
    /// Relaxed success (the notebooks' post-hoc relabelling, see the module doc): a food
    /// contact with |azimuth| within this cone, the capture cone of the environment that
    /// rewarded it (80° in the training env, 45° in the Monte Carlo env; an experiment spec
    /// must give its task's `capture_cone_deg`). Not below `success_cone_deg`, so that every
    /// strict success is a relaxed one.
    pub relaxed_cone_deg: f64,
    /// How `miss` is told from `wrong_way`; unset, the labeller's owner chooses by the arena
    /// (`brooks-bat`: [`Sides::Y`] in the paper's box and donut, [`Sides::Target`] elsewhere).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sides: Option<Sides>,
}

impl LabelRules {
    pub const MAZE: Self = Self {
        trap: false,
        sides: None,
        success_cone_deg: 45.0,
        bail_distance_m: 0.5,
        bail_cone_deg: 10.0,
        intentional_cone_deg: 45.0,
        relaxed_cone_deg: 80.0,
    };
    pub const TRAP: Self = Self {
        trap: true,
        bail_distance_m: 1.5,
        bail_cone_deg: 30.0,
        ..Self::MAZE
    };
}

impl Validate for LabelRules {
    fn validate(&self, v: &mut Validator) {
        for (key, value) in [
            ("success_cone_deg", self.success_cone_deg),
            ("bail_cone_deg", self.bail_cone_deg),
            ("intentional_cone_deg", self.intentional_cone_deg),
            ("relaxed_cone_deg", self.relaxed_cone_deg),
        ] {
            v.within(key, value, 0.0, 180.0);
        }
        v.within("bail_distance_m", self.bail_distance_m, 0.0, 100.0);
        v.require(
            "relaxed_cone_deg",
            self.relaxed_cone_deg >= self.success_cone_deg,
            || {
                format!(
                    "{} is narrower than success_cone_deg ({}): a relaxed success must count every strict one",
                    self.relaxed_cone_deg, self.success_cone_deg
                )
            },
        );
    }
}

/// The labelled outcome.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    pub label: Label,
    /// Success, or (not a trap) a food contact within the relaxed cone.
    pub relaxed_success: bool,
}

impl Outcome {
    /// The label as the paper's notebook counts it: relaxed successes are successes, every
    /// other episode keeps its label.
    pub fn as_reported(&self) -> Label {
        if self.relaxed_success {
            Label::Success
        } else {
            self.label
        }
    }
}

/// Success: a food contact within the success cone.
pub fn is_success(rules: &LabelRules, ending: Ending) -> bool {
    !rules.trap && matches!(ending, Ending::FoodContact { azimuth_deg } if azimuth_deg.abs() <= rules.success_cone_deg)
}

/// Bail: the target was ever near and ahead, strictly within the thresholds.
pub fn is_bail(rules: &LabelRules, track: &[TrackSample]) -> bool {
    track
        .iter()
        .any(|s| s.target_distance_m < rules.bail_distance_m && s.target_azimuth_deg.abs() < rules.bail_cone_deg)
}

/// Miss or wrong-way, by the last recorded y (the paper's rule, [`Sides::Y`]).
pub fn side(track: &[TrackSample]) -> Label {
    side_by(Sides::Y, track)
}

/// Miss or wrong-way, by `sides`.
pub fn side_by(sides: Sides, track: &[TrackSample]) -> Label {
    let far = match (sides, track.first(), track.last()) {
        (Sides::Y, _, Some(last)) => last.pose.y_m() > 0.0,
        // Written so that a missing target (infinite distances) is the near side.
        (Sides::Target, Some(first), Some(last)) => last.target_distance_m < first.target_distance_m,
        _ => false,
    };
    if far {
        Label::Miss
    } else {
        Label::WrongWay
    }
}

/// Intentional or accidental, by the target's azimuth at the last recorded pose.
pub fn collision_kind(rules: &LabelRules, track: &[TrackSample]) -> Label {
    match track.last() {
        Some(s) if s.target_azimuth_deg.abs() < rules.intentional_cone_deg => Label::CollisionIntentional,
        _ => Label::CollisionAccidental,
    }
}

/// Relaxed success: a food contact within the relaxed cone (the contacts the environment
/// rewarded; see the module doc).
pub fn is_relaxed_success(rules: &LabelRules, ending: Ending) -> bool {
    !rules.trap && matches!(ending, Ending::FoodContact { azimuth_deg } if azimuth_deg.abs() <= rules.relaxed_cone_deg)
}

/// The label of an episode: success; else a collision (accidental or intentional); else
/// miss or wrong-way by the rules' [`Sides`] (the paper's last recorded y when unset),
/// overridden by bail.
pub fn label(rules: &LabelRules, track: &[TrackSample], ending: Ending) -> Outcome {
    let success = is_success(rules, ending);
    let label = if success {
        Label::Success
    } else if ending == Ending::Collision {
        collision_kind(rules, track)
    } else if is_bail(rules, track) {
        Label::Bail
    } else {
        side_by(rules.sides.unwrap_or(Sides::Y), track)
    };
    Outcome {
        label,
        relaxed_success: success || is_relaxed_success(rules, ending),
    }
}

/// The rates of a battery: the fraction of its episodes with each label, `collision` for both
/// kinds together, and `relaxed_success` (see the module doc). The serde names are the keys of
/// `brooks run --json` and of `results.json`; [`Rates::KEYS`] lists them in that order.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rates {
    pub success: f64,
    pub relaxed_success: f64,
    pub collision: f64,
    pub collision_accidental: f64,
    pub collision_intentional: f64,
    pub miss: f64,
    pub bail: f64,
    pub wrong_way: f64,
}

impl Rates {
    /// The keys, in the order tables print them (a test holds them to the serde names).
    pub const KEYS: [&'static str; 8] = [
        "success",
        "relaxed_success",
        "collision",
        "collision_accidental",
        "collision_intentional",
        "miss",
        "bail",
        "wrong_way",
    ];

    /// The rate of a key of [`Rates::KEYS`].
    pub fn get(&self, key: &str) -> Option<f64> {
        Some(match key {
            "success" => self.success,
            "relaxed_success" => self.relaxed_success,
            "collision" => self.collision,
            "collision_accidental" => self.collision_accidental,
            "collision_intentional" => self.collision_intentional,
            "miss" => self.miss,
            "bail" => self.bail,
            "wrong_way" => self.wrong_way,
            _ => return None,
        })
    }

    /// (key, rate) in the order of [`Rates::KEYS`].
    pub fn entries(&self) -> impl Iterator<Item = (&'static str, f64)> + '_ {
        Self::KEYS.iter().map(|k| (*k, self.get(k).unwrap_or(0.0)))
    }

    /// The rate of one label.
    pub fn of(&self, label: Label) -> f64 {
        self.get(label.name()).unwrap_or(0.0)
    }

    /// Count `outcomes` with `label` choosing each episode's label (strict or as reported).
    fn count(outcomes: &[Outcome], label: fn(&Outcome) -> Label) -> Self {
        let n = outcomes.len().max(1) as f64;
        let share = |f: &dyn Fn(&Outcome) -> bool| outcomes.iter().filter(|o| f(o)).count() as f64 / n;
        let is = |l: Label| move |o: &Outcome| label(o) == l;
        Self {
            success: share(&is(Label::Success)),
            relaxed_success: share(&|o| o.relaxed_success),
            collision: share(&|o| matches!(label(o), Label::CollisionAccidental | Label::CollisionIntentional)),
            collision_accidental: share(&is(Label::CollisionAccidental)),
            collision_intentional: share(&is(Label::CollisionIntentional)),
            miss: share(&is(Label::Miss)),
            bail: share(&is(Label::Bail)),
            wrong_way: share(&is(Label::WrongWay)),
        }
    }
}

/// Rates of a battery, labels counted strictly (the test script's count).
pub fn rates(outcomes: &[Outcome]) -> Rates {
    Rates::count(outcomes, |o| o.label)
}

/// The same labels counted as the paper reports them ([`Outcome::as_reported`]): the rates
/// to set beside the paper's (its success, miss, bail and wrong-way sum to 100 % after the
/// relabelling). `relaxed_success` is the same figure in both countings, and equals the
/// success counted this way.
pub fn reported_rates(outcomes: &[Outcome]) -> Rates {
    Rates::count(outcomes, Outcome::as_reported)
}

/// One episode as the foraging protocol records it: its label and relaxed success, how it
/// ended, its recorded track (the state before each action) and its captures.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ForagingEpisode {
    pub outcome: Outcome,
    pub ending: Ending,
    /// Ended at the time limit.
    pub timed_out: bool,
    pub captures: u32,
    pub track: Vec<TrackSample>,
}

impl EpisodeOutcome for ForagingEpisode {
    fn label(&self) -> &str {
        self.outcome.label.name()
    }
}

/// The rates of a foraging battery, both countings.
///
/// Two food contacts, at 12° and at 60° off the heading: the strict and the paper's counts differ:
///
/// ```
/// use brooks::Pose;
/// use brooks_worlds::outcome::{label, Ending, ForagingEpisode, ForagingRates, LabelRules, TrackSample};
/// # use brooks::battery::{BatteryReport, EpisodeResult};
/// # /// A battery's report of these kept episodes.
/// # fn battery(outcomes: Vec<ForagingEpisode>) -> BatteryReport<ForagingEpisode> {
/// #     let n = outcomes.len() as u64;
/// #     let episodes = (0..n).zip(outcomes).map(|(index, outcome)| EpisodeResult {
/// #         index, seed: index, steps: 1, truncated: false, selections: vec![1],
/// #         scores: Vec::new(), scores_per_step: 0, outcome,
/// #     });
/// #     BatteryReport {
/// #         name: "box-maze".into(), attempts: n, reached: n, shard: (0, 1), wanted: n,
/// #         loops: vec!["avoid".into(), "approach".into()], episodes: episodes.collect(), traces: Vec::new(),
/// #     }
/// # }
///
/// // The last recorded state: up the east tunnel (y > 0), the food 1 m away.
/// let pose = Pose::new(5.5, 1.0, 1.57);
/// let track = vec![TrackSample { pose, target_distance_m: 1.0, target_azimuth_deg: 20.0 }];
/// let contact = |azimuth_deg: f64| {
///     let ending = Ending::FoodContact { azimuth_deg };
///     let outcome = label(&LabelRules::MAZE, &track, ending);
///     ForagingEpisode { outcome, ending, timed_out: false, captures: 1, track: track.clone() }
/// };
/// let report = battery(vec![contact(12.0), contact(60.0)]);
/// assert_eq!(report.rates().success, 0.5); // the test script's 45° cone
/// assert_eq!(report.rates().miss, 0.5); // the wide contact, labelled by its side
/// assert_eq!(report.reported_rates().success, 1.0); // both within the rewarded 80°
/// ```
pub trait ForagingRates {
    /// Labels counted strictly (the test script's count).
    fn rates(&self) -> Rates;
    /// Labels counted as the paper reports them ([`reported_rates`]).
    fn reported_rates(&self) -> Rates;
}

impl ForagingRates for BatteryReport<ForagingEpisode> {
    fn rates(&self) -> Rates {
        rates(&self.episodes.iter().map(|e| e.outcome.outcome).collect::<Vec<_>>())
    }

    fn reported_rates(&self) -> Rates {
        reported_rates(&self.episodes.iter().map(|e| e.outcome.outcome).collect::<Vec<_>>())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(x: f64, y: f64, d: f64, az: f64) -> TrackSample {
        TrackSample {
            pose: Pose::new(x, y, 0.0),
            target_distance_m: d,
            target_azimuth_deg: az,
        }
    }

    /// A track down the south tunnel and up the east one, ending at (5.5, y_end).
    fn track(y_end: f64, nearest: (f64, f64)) -> Vec<TrackSample> {
        vec![
            at(0.0, -5.5, 6.0, 40.0),
            at(5.5, -3.0, 3.0, 5.0),
            at(5.5, 0.5, nearest.0, nearest.1),
            at(5.5, y_end, 2.0, 120.0),
        ]
    }

    #[test]
    fn success_needs_contact_within_the_cone() {
        let r = LabelRules::MAZE;
        assert!(is_success(&r, Ending::FoodContact { azimuth_deg: -45.0 }));
        assert!(!is_success(&r, Ending::FoodContact { azimuth_deg: 46.0 }));
        assert!(!is_success(&LabelRules::TRAP, Ending::FoodContact { azimuth_deg: 0.0 }));
        let o = label(&r, &track(1.0, (1.0, 3.0)), Ending::FoodContact { azimuth_deg: 12.0 });
        assert_eq!(
            o,
            Outcome {
                label: Label::Success,
                relaxed_success: true
            }
        );
    }

    #[test]
    fn a_wide_contact_is_labelled_by_its_side() {
        let o = label(
            &LabelRules::MAZE,
            &track(1.0, (1.0, 3.0)),
            Ending::FoodContact { azimuth_deg: 60.0 },
        );
        assert_eq!(o.label, Label::Miss);
    }

    #[test]
    fn miss_and_wrong_way_follow_the_last_recorded_y() {
        assert_eq!(
            label(&LabelRules::MAZE, &track(4.5, (1.0, 3.0)), Ending::Other).label,
            Label::Miss
        );
        assert_eq!(
            label(&LabelRules::MAZE, &track(-0.2, (1.0, 3.0)), Ending::Other).label,
            Label::WrongWay
        );
        assert_eq!(side(&[]), Label::WrongWay);
    }

    #[test]
    fn by_the_target_the_far_side_is_nearer_the_target_than_the_start() {
        let by_target = LabelRules {
            sides: Some(Sides::Target),
            ..LabelRules::MAZE
        };
        // 6 m from the target at the start: 2 m at the end is the far side, whatever y.
        assert_eq!(
            label(&by_target, &track(-0.2, (1.0, 3.0)), Ending::Other).label,
            Label::Miss
        );
        let mut away = track(4.5, (1.0, 3.0));
        away.last_mut().unwrap().target_distance_m = 6.5;
        assert_eq!(label(&by_target, &away, Ending::Other).label, Label::WrongWay);
        assert_eq!(
            label(&LabelRules::MAZE, &away, Ending::Other).label,
            Label::Miss,
            "by y"
        );
        // No target heard of: the near side.
        let lost = [
            at(0.0, 0.0, f64::INFINITY, f64::NAN),
            at(0.0, 3.0, f64::INFINITY, f64::NAN),
        ];
        assert_eq!(side_by(Sides::Target, &lost), Label::WrongWay);
        assert_eq!(side_by(Sides::Target, &[]), Label::WrongWay);
    }

    #[test]
    fn the_sides_rule_reads_from_the_labels_and_is_left_out_unset() {
        let rules: LabelRules = toml::from_str(
            "success_cone_deg = 45.0\nbail_distance_m = 0.5\nbail_cone_deg = 10.0\nintentional_cone_deg = 45.0\nrelaxed_cone_deg = 80.0\nsides = \"target\"",
        )
        .unwrap();
        assert_eq!(rules.sides, Some(Sides::Target));
        let json = serde_json::to_string(&LabelRules::MAZE).unwrap();
        assert!(!json.contains("sides"), "{json}");
    }

    #[test]
    fn bail_overrides_the_side_with_strict_thresholds() {
        let r = LabelRules::MAZE;
        assert_eq!(label(&r, &track(4.5, (0.45, 8.0)), Ending::Other).label, Label::Bail);
        assert_eq!(
            label(&r, &track(4.5, (0.5, 8.0)), Ending::Other).label,
            Label::Miss,
            "0.5 m is not < 0.5 m"
        );
        assert_eq!(
            label(&r, &track(4.5, (0.3, 10.0)), Ending::Other).label,
            Label::Miss,
            "10° is not < 10°"
        );
        // The trap protocol's looser thresholds.
        assert_eq!(
            label(&LabelRules::TRAP, &track(4.5, (1.4, 25.0)), Ending::Other).label,
            Label::Bail
        );
        assert_eq!(
            label(&LabelRules::MAZE, &track(4.5, (1.4, 25.0)), Ending::Other).label,
            Label::Miss
        );
    }

    #[test]
    fn collisions_are_intentional_when_the_target_was_ahead() {
        let mut t = track(1.0, (1.0, 3.0));
        t.last_mut().unwrap().target_azimuth_deg = 20.0;
        assert_eq!(
            label(&LabelRules::TRAP, &t, Ending::Collision).label,
            Label::CollisionIntentional
        );
        t.last_mut().unwrap().target_azimuth_deg = -50.0;
        let o = label(&LabelRules::TRAP, &t, Ending::Collision);
        assert_eq!(
            o,
            Outcome {
                label: Label::CollisionAccidental,
                relaxed_success: false
            }
        );
        // A collision is never relabelled bail, whatever came before.
        let t = track(1.0, (0.2, 1.0));
        assert!(matches!(
            label(&LabelRules::MAZE, &t, Ending::Collision).label,
            Label::CollisionAccidental
        ));
    }

    #[test]
    fn relaxed_success_counts_a_contact_within_the_rewarded_cone() {
        let r = LabelRules::MAZE;
        let wide = label(&r, &track(4.5, (1.0, 30.0)), Ending::FoodContact { azimuth_deg: -60.0 });
        assert_eq!(
            wide,
            Outcome {
                label: Label::Miss,
                relaxed_success: true
            }
        );
        assert_eq!(wide.as_reported(), Label::Success);
        assert!(is_relaxed_success(&r, Ending::FoodContact { azimuth_deg: 80.0 }));
        let too_wide = label(&r, &track(4.5, (1.0, 30.0)), Ending::FoodContact { azimuth_deg: 80.5 });
        assert!(!too_wide.relaxed_success);
        assert_eq!(too_wide.as_reported(), Label::Miss);
        // Without a contact nothing is relaxed, however close the track came.
        let pass = label(&r, &track(4.5, (0.35, 2.0)), Ending::Other);
        assert!(!pass.relaxed_success);
        assert_eq!(pass.as_reported(), Label::Bail);
        assert!(!label(&r, &track(4.5, (0.35, 2.0)), Ending::Collision).relaxed_success);
        // A trap has no success of either kind.
        let trap = label(
            &LabelRules::TRAP,
            &track(4.5, (1.0, 5.0)),
            Ending::FoodContact { azimuth_deg: 5.0 },
        );
        assert!(!trap.relaxed_success);
    }

    #[test]
    fn a_relaxed_cone_narrower_than_the_success_cone_is_refused() {
        let mut v = Validator::new();
        LabelRules::MAZE.validate(&mut v);
        assert!(v.finish().is_empty());
        let mut v = Validator::new();
        LabelRules {
            relaxed_cone_deg: 30.0,
            ..LabelRules::MAZE
        }
        .validate(&mut v);
        let problems = v.finish();
        assert_eq!(problems.len(), 1);
        assert!(problems[0].reason.contains("narrower"), "{problems:?}");
    }

    #[test]
    fn rates_sum_to_one_over_the_labels() {
        let outcomes = [
            Outcome {
                label: Label::Success,
                relaxed_success: true,
            },
            Outcome {
                label: Label::Miss,
                relaxed_success: true,
            },
            Outcome {
                label: Label::CollisionIntentional,
                relaxed_success: false,
            },
            Outcome {
                label: Label::WrongWay,
                relaxed_success: false,
            },
        ];
        let r = rates(&outcomes);
        let total: f64 = Label::ALL.iter().map(|l| r.of(*l)).sum();
        assert!((total - 1.0).abs() < 1e-12);
        assert_eq!(r.collision, 0.25);
        assert_eq!(r.relaxed_success, 0.5);
        // As reported, the relaxed miss is a success and the labels still sum to one.
        let reported = reported_rates(&outcomes);
        let total: f64 = Label::ALL.iter().map(|l| reported.of(*l)).sum();
        assert!((total - 1.0).abs() < 1e-12);
        assert_eq!(reported.success, 0.5);
        assert_eq!(reported.miss, 0.0);
        assert_eq!(reported.collision, 0.25);
        assert_eq!(reported.relaxed_success, reported.success);
    }

    #[test]
    fn the_rate_keys_are_the_serde_names_in_order() {
        let r = Rates {
            success: 1.0,
            relaxed_success: 2.0,
            collision: 3.0,
            collision_accidental: 4.0,
            collision_intentional: 5.0,
            miss: 6.0,
            bail: 7.0,
            wrong_way: 8.0,
        };
        let json = serde_json::to_value(r).unwrap();
        let keys: Vec<&str> = json.as_object().unwrap().keys().map(String::as_str).collect();
        let mut sorted = Rates::KEYS.to_vec();
        sorted.sort_unstable();
        assert_eq!(keys, sorted);
        for (i, (key, value)) in r.entries().enumerate() {
            assert_eq!(json[key], value);
            assert_eq!(value, (i + 1) as f64);
        }
        for label in Label::ALL {
            assert!(r.get(label.name()).is_some(), "{label:?}");
        }
    }

    mod properties {
        use super::*;
        use proptest::prelude::*;

        fn ending() -> impl Strategy<Value = Ending> {
            prop_oneof![
                (-180.0..180.0f64).prop_map(|azimuth_deg| Ending::FoodContact { azimuth_deg }),
                Just(Ending::Collision),
                Just(Ending::Other),
            ]
        }

        fn sample() -> impl Strategy<Value = TrackSample> {
            (-8.0..8.0f64, -8.0..8.0f64, 0.0..12.0f64, -180.0..180.0f64).prop_map(|(x, y, d, az)| TrackSample {
                pose: Pose::new(x, y, 0.0),
                target_distance_m: d,
                target_azimuth_deg: az,
            })
        }

        proptest! {
            /// What a user would state of the two countings, for any cones with
            /// success ≤ relaxed: every strict success is a relaxed one; a relaxed success is
            /// a food contact within the relaxed cone and nothing else; traps have neither;
            /// as reported, only relaxed successes change label.
            #[test]
            fn relaxed_success_widens_strict_success_and_nothing_else(
                trap in any::<bool>(),
                success_cone_deg in 0.0..90.0f64,
                widening_deg in 0.0..90.0f64,
                ending in ending(),
                track in proptest::collection::vec(sample(), 0..20),
            ) {
                let relaxed_cone_deg = success_cone_deg + widening_deg;
                let base = if trap { LabelRules::TRAP } else { LabelRules::MAZE };
                let rules = LabelRules { success_cone_deg, relaxed_cone_deg, ..base };
                let o = label(&rules, &track, ending);
                let contact = match ending {
                    Ending::FoodContact { azimuth_deg } => Some(azimuth_deg.abs()),
                    _ => None,
                };
                prop_assert_eq!(o.label == Label::Success, !trap && contact.is_some_and(|a| a <= success_cone_deg));
                prop_assert_eq!(o.relaxed_success, !trap && contact.is_some_and(|a| a <= relaxed_cone_deg));
                if o.label == Label::Success {
                    prop_assert!(o.relaxed_success);
                }
                if o.relaxed_success {
                    prop_assert_eq!(o.as_reported(), Label::Success);
                } else {
                    prop_assert_eq!(o.as_reported(), o.label);
                }
            }

            /// Over a battery: as reported, success is the relaxed rate, no other label grows,
            /// and the labels still sum to one.
            #[test]
            fn reported_rates_move_relaxed_successes_only(
                outcomes in proptest::collection::vec(
                    (0..Label::ALL.len(), any::<bool>()).prop_map(|(i, relaxed)| Outcome {
                        label: Label::ALL[i],
                        relaxed_success: relaxed || Label::ALL[i] == Label::Success,
                    }),
                    1..50,
                ),
            ) {
                let strict = rates(&outcomes);
                let reported = reported_rates(&outcomes);
                prop_assert!((reported.success - strict.relaxed_success).abs() < 1e-12);
                let total: f64 = Label::ALL.iter().map(|l| reported.of(*l)).sum();
                prop_assert!((total - 1.0).abs() < 1e-9);
                for l in Label::ALL.iter().filter(|l| **l != Label::Success) {
                    prop_assert!(reported.of(*l) <= strict.of(*l) + 1e-12);
                }
            }
        }
    }
}
