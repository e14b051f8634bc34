//! The viewer's page data: recorded episodes turned into the columns the page draws.
//!
//! The contract with the page is `cli/src/view/PAGE.md`; the structs below are it, field for
//! field. Poses keep every bit of the trace (tests compare them); the other numbers are shown
//! to a reader and go out at `f32` precision, which keeps a 1000-step page with percepts at
//! about 0.75 MB (`cli/tests/view_browser.rs` prints the figure). Non-finite numbers go out as `null` (JSON has no NaN).

use brooks::arbiter::{Choice, ScoreKind};
use brooks::lifecycle::LifecycleEvent;
use brooks::trace::read::{RecordedEpisode, TraceReadError};
use serde::Serialize;
use serde_json::Value;
use std::collections::BTreeMap;

/// The version of the contract, checked by the page.
pub const FORMAT: &str = "brooks-view/1";

/// Everything the page shows (PAGE.md, "PageData").
#[derive(Clone, Debug, Serialize)]
pub struct PageData {
    pub format: &'static str,
    pub title: String,
    /// What makes two traces' comparison doubtful (different experiments, arenas, loops,
    /// seeds), shown above the columns.
    pub warnings: Vec<String>,
    pub traces: Vec<TraceIndex>,
    /// Inlined episodes by `"<trace>/<episode>"`; absent when served.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub episodes: Option<BTreeMap<String, EpisodeView>>,
    pub selected: u64,
}

/// A seed as a decimal string: seeds use all 64 bits, and JavaScript's numbers hold 53.
fn decimal<S: serde::Serializer>(seed: &u64, s: S) -> Result<S::Ok, S::Error> {
    s.collect_str(seed)
}

/// The key of an episode in [`PageData::episodes`].
pub fn episode_key(trace: usize, episode: u64) -> String {
    format!("{trace}/{episode}")
}

#[derive(Clone, Debug, Serialize)]
pub struct TraceIndex {
    pub name: String,
    /// The task its run label names (or its experiment's), when the viewer could resolve it.
    pub task: Option<String>,
    /// The task's outcome labels and which are failures, for the colours and the filter.
    pub outcomes: Vec<OutcomeView>,
    pub episodes: Vec<EpisodeSummary>,
}

/// An outcome label a task declares.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OutcomeView {
    pub name: String,
    pub failure: bool,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EpisodeSummary {
    pub episode: u64,
    #[serde(serialize_with = "decimal")]
    pub seed: u64,
    pub steps: u64,
    pub outcome: String,
    pub inline: bool,
}

/// What the run's label lets the viewer rebuild: the arena and the experiment's name.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ArenaView {
    pub classes: Vec<ClassView>,
    pub objects: Vec<ObjectView>,
    pub view: Option<FieldOfView>,
    /// The class of the target the task places (its position is the episode's `target`), and
    /// where its opening faces.
    pub target: Option<TargetClass>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TargetClass {
    /// Index into [`ArenaView::classes`].
    pub class: usize,
    pub orientation_deg: Option<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ClassView {
    pub name: String,
    pub contact_radius_m: f64,
    pub oriented: bool,
    /// What touching it does in this task (`obstacle`, `food`, `goal`): the page's default
    /// colour for it.
    pub role: &'static str,
    /// The colour (`#rrggbb`) and shape the class declares; no colour: the role's default.
    pub colour: Option<String>,
    pub shape: &'static str,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ObjectView {
    pub x: f64,
    pub y: f64,
    /// Index into [`ArenaView::classes`].
    pub class: usize,
    pub orientation_deg: Option<f64>,
}

/// What the body hears: objects within `range_m` and `±half_angle_deg` of its heading.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct FieldOfView {
    pub range_m: f64,
    pub half_angle_deg: f64,
}

/// One episode as columns over its steps (PAGE.md, "EpisodeView").
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EpisodeView {
    pub trace: usize,
    pub episode: u64,
    #[serde(serialize_with = "decimal")]
    pub seed: u64,
    pub arbiter: String,
    pub experiment: Option<String>,
    pub loops: Vec<String>,
    pub score_kind: ScoreKind,
    pub arena: Option<ArenaView>,
    pub start: PoseView,
    pub n: usize,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub heading: Vec<f64>,
    pub driver: Vec<i64>,
    pub command: Commands,
    pub proposals: Vec<Commands>,
    pub cues: Vec<CueColumn>,
    /// One column per score over the steps: loop `i`'s for Q-values and utilities, layer
    /// `i`'s (top first, 1 active, 0 not) for layer activity.
    pub scores: Option<Vec<Vec<Option<f32>>>>,
    pub rules: Rules,
    pub reward: Vec<f32>,
    pub lifecycle: Vec<LifecycleAt>,
    pub events: Vec<EventAt>,
    pub target: Option<Track>,
    pub percept: Option<Ears>,
    /// The task's other percept channels (a spectrum), one row per step.
    pub channels: Vec<ChannelView>,
    pub end: EndView,
    pub outcome: String,
    /// Why the arena could not be rebuilt from the run label, when it could not.
    pub arena_problem: Option<String>,
}

/// What the run's label rebuilt for the page, through its task.
#[derive(Clone, Debug, Default)]
pub struct Rebuilt {
    pub experiment: Option<String>,
    pub arena: Option<ArenaView>,
    /// Why the arena is missing, said where it would be drawn.
    pub problem: Option<String>,
    /// Where the recorded percept's channels are (the task's); none: the envelope at the top
    /// of the percept, the reference bat's layout.
    pub channels: Vec<brooks_tasks::PerceptChannel>,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PoseView {
    pub x: f64,
    pub y: f64,
    pub heading: f64,
}

/// Linear (m/s) and angular (rad/s) speeds over the steps.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Commands {
    pub linear: Vec<f32>,
    pub angular: Vec<f32>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CueColumn {
    pub name: String,
    pub unit: &'static str,
    pub values: Vec<Option<f32>>,
}

/// The arbiter's rule names, once each, and the rule of each step (`-1`: none).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Rules {
    pub names: Vec<String>,
    pub index: Vec<i64>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LifecycleAt {
    pub step: usize,
    #[serde(flatten)]
    pub event: LifecycleEvent,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EventAt {
    pub step: usize,
    pub kind: String,
    /// Index into the arena's objects; `None` for the task's target or an event without one.
    pub object: Option<usize>,
    /// A boundary's name.
    pub name: Option<String>,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Track {
    pub x: Vec<Option<f64>>,
    pub y: Vec<Option<f64>>,
}

/// Both ears' envelopes, row-major over the steps.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Ears {
    pub bins: usize,
    pub left: Vec<f32>,
    pub right: Vec<f32>,
}

/// One named channel of one row per step (a spectrum's bins), row-major over the steps.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ChannelView {
    pub name: String,
    pub description: String,
    pub bins: usize,
    pub values: Vec<f32>,
}

/// Rows of `bins` values over the steps, a step without its row filled with NaN.
#[derive(Clone, Debug, Default)]
struct Rows {
    bins: Option<usize>,
    values: Vec<f32>,
}

impl Rows {
    /// Step `t`'s row; its width must be every other step's (and at most [`MAX_BINS`]).
    fn push(&mut self, t: usize, row: &[f64]) -> Result<(), String> {
        let bins = *self.bins.get_or_insert(row.len());
        if row.len() != bins || bins > MAX_BINS {
            return Err(format!(
                "step {t}: a percept row of {} bins where every step's has {bins} (at most {MAX_BINS})",
                row.len()
            ));
        }
        // A step without a percept before this one would shift the rows: fill it.
        self.values.resize(t * bins, f32::NAN);
        self.values.extend(row.iter().map(|&v| v as f32));
        Ok(())
    }

    /// The rows of `n` steps.
    fn finish(mut self, n: usize) -> (usize, Vec<f32>) {
        let bins = self.bins.unwrap_or(0);
        self.values.resize(n * bins, f32::NAN);
        (bins, self.values)
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EndView {
    pub steps: u64,
    pub total_reward: f64,
    pub terminated: bool,
    pub truncated: bool,
    pub loop_ending: Option<LifecycleEvent>,
}

/// The widest percept the waterfall draws (the bat's has 50 bins): a canvas column per bin.
pub const MAX_BINS: usize = 4096;

/// How an episode ended when no protocol labels it: the loop ending that ended it, else
/// terminated or truncated.
pub fn plain_outcome(episode: &RecordedEpisode) -> String {
    let end = &episode.end;
    match &end.loop_ending {
        Some(e) => {
            let name = episode.header.loops.get(e.loop_index).map_or("?", String::as_str);
            format!(
                "loop {}: {name}",
                serde_json::to_value(e.kind)
                    .ok()
                    .and_then(|v| v.as_str().map(String::from))
                    .unwrap_or_default()
            )
        }
        None if end.terminated => "terminated".to_string(),
        None => "truncated".to_string(),
    }
}

/// The unit a cue's name gives by its suffix (the workspace's naming rule: `onset_distance_m`,
/// `iid_db`, `speed_m_s`).
pub fn unit_of(name: &str) -> &'static str {
    const SUFFIXES: [(&str, &str); 9] = [
        ("_m_s", "m/s"),
        ("_rad_s", "rad/s"),
        ("_db", "dB"),
        ("_deg", "°"),
        ("_rad", "rad"),
        ("_hz", "Hz"),
        ("_bin", "bin"),
        ("_m", "m"),
        ("_s", "s"),
    ];
    SUFFIXES
        .iter()
        .find(|(suffix, _)| name.ends_with(suffix))
        .map_or("", |(_, unit)| unit)
}

/// A JSON number (or boolean flag as 0/1) as a finite value.
fn number(v: &Value) -> Option<f64> {
    match v {
        Value::Number(n) => n.as_f64(),
        Value::Bool(b) => Some(f64::from(u8::from(*b))),
        _ => None,
    }
}

/// The numeric fields of a cue frame: an object's keys in order, or an array's positions.
fn cue_fields(cues: &Value) -> Vec<(String, Option<f64>)> {
    match cues {
        Value::Object(map) => map.iter().map(|(k, v)| (k.clone(), number(v))).collect(),
        Value::Array(items) => items
            .iter()
            .enumerate()
            .map(|(i, v)| (format!("cue {i}"), number(v)))
            .collect(),
        other => vec![("cue".to_string(), number(other))],
    }
}

fn pose_of(info: &Value, path: &str, line: usize, what: &str) -> Result<PoseView, TraceReadError> {
    let pose = info.get("pose");
    let field = |k: &str| pose.and_then(|p| p.get(k)).and_then(Value::as_f64);
    match (field("x_m"), field("y_m"), field("heading_rad")) {
        (Some(x), Some(y), Some(heading)) => Ok(PoseView { x, y, heading }),
        _ => Err(TraceReadError {
            path: path.to_string(),
            line,
            reason: format!(
                "{what}: `info.pose` with x_m, y_m and heading_rad is missing; the viewer draws the body from it"
            ),
        }),
    }
}

fn numbers(v: &Value) -> Option<Vec<f64>> {
    v.as_array()?.iter().map(number).collect()
}

fn ears(percept: &Value) -> Option<(Vec<f64>, Vec<f64>)> {
    Some((numbers(percept.get("left")?)?, numbers(percept.get("right")?)?))
}

/// The reference bat's layout: the envelope is the whole percept.
fn envelope_at_top() -> Vec<brooks_tasks::PerceptChannel> {
    vec![brooks_tasks::PerceptChannel {
        name: "envelope".into(),
        pointer: String::new(),
        description: "the cochlear envelope of the left and right ear".into(),
    }]
}

/// Convert one recorded episode of trace `trace` (read from `path`), with what the run's label
/// rebuilt and its outcome. The percept's channels are read where the task says: the first
/// with both ears is the envelope, any other row of numbers a channel of its own.
pub fn episode_view(
    path: &str,
    trace: usize,
    episode: &RecordedEpisode,
    rebuilt: &Rebuilt,
    outcome: String,
) -> Result<EpisodeView, TraceReadError> {
    let (experiment, arena) = (rebuilt.experiment.clone(), rebuilt.arena.clone());
    let layout = if rebuilt.channels.is_empty() {
        envelope_at_top()
    } else {
        rebuilt.channels.clone()
    };
    let n = episode.steps.len();
    let loops = episode.header.loops.clone();
    let start = pose_of(&episode.reset, path, episode.reset_line, "reset")?;
    let arena_len = arena.as_ref().map(|a| a.objects.len());
    let cue_names: Vec<String> = episode
        .steps
        .first()
        .map(|s| cue_fields(&s.cues).into_iter().map(|(k, _)| k).collect())
        .unwrap_or_default();
    let mut view = EpisodeView {
        trace,
        episode: episode.header.episode,
        seed: episode.header.seed,
        arbiter: episode.header.arbiter.clone(),
        experiment,
        score_kind: ScoreKind::None,
        arena,
        start,
        n,
        x: Vec::with_capacity(n),
        y: Vec::with_capacity(n),
        heading: Vec::with_capacity(n),
        driver: Vec::with_capacity(n),
        command: Commands::default(),
        proposals: vec![Commands::default(); loops.len()],
        cues: cue_names
            .iter()
            .map(|name| CueColumn {
                name: name.clone(),
                unit: unit_of(name),
                values: Vec::with_capacity(n),
            })
            .collect(),
        scores: None,
        rules: Rules::default(),
        reward: Vec::with_capacity(n),
        lifecycle: Vec::new(),
        events: Vec::new(),
        target: None,
        percept: None,
        channels: Vec::new(),
        end: EndView {
            steps: episode.end.steps,
            total_reward: episode.end.total_reward,
            terminated: episode.end.terminated,
            truncated: episode.end.truncated,
            loop_ending: episode.end.loop_ending,
        },
        outcome,
        arena_problem: rebuilt.problem.clone(),
        loops,
    };
    // One column per score: per loop for Q-values and utilities, per layer (top first) for
    // layer activity, as many as the widest step gives.
    let width = episode
        .steps
        .iter()
        .map(|s| s.decision.reasons.scores.len())
        .max()
        .unwrap_or(0);
    let mut scores: Vec<Vec<Option<f32>>> = vec![Vec::with_capacity(n); width];
    let mut any_scores = false;
    let mut target = Track::default();
    let mut any_target = false;
    // The envelope's two ears, and the other channels' rows, by the layout's order.
    let mut ear_rows: Option<(usize, Rows, Rows)> = None;
    let mut channel_rows: Vec<Option<Rows>> = vec![None; layout.len()];
    for (t, s) in episode.steps.iter().enumerate() {
        let pose = pose_of(&s.info, path, s.line, &format!("step {t}"))?;
        view.x.push(pose.x);
        view.y.push(pose.y);
        view.heading.push(pose.heading);
        view.driver.push(match s.decision.choice {
            Choice::Select(i) => i as i64,
            Choice::Fuse(_) => -1,
        });
        view.command.linear.push(s.command.linear_m_s as f32);
        view.command.angular.push(s.command.angular_rad_s as f32);
        for (i, column) in view.proposals.iter_mut().enumerate() {
            let p = s.proposals.get(i);
            column.linear.push(p.map_or(f32::NAN, |p| p.linear_m_s as f32));
            column.angular.push(p.map_or(f32::NAN, |p| p.angular_rad_s as f32));
        }
        let fields: BTreeMap<String, Option<f64>> = cue_fields(&s.cues).into_iter().collect();
        for column in &mut view.cues {
            column
                .values
                .push(fields.get(&column.name).copied().flatten().map(|v| v as f32));
        }
        let reasons = &s.decision.reasons;
        if !reasons.scores.is_empty() {
            any_scores = true;
            view.score_kind = reasons.kind;
        }
        for (i, column) in scores.iter_mut().enumerate() {
            column.push(reasons.scores.get(i).map(|&v| v as f32));
        }
        view.rules.index.push(match &reasons.rule {
            None => -1,
            Some(rule) => match view.rules.names.iter().position(|r| r == rule) {
                Some(i) => i as i64,
                None => {
                    view.rules.names.push(rule.to_string());
                    view.rules.names.len() as i64 - 1
                }
            },
        });
        view.reward.push(s.reward as f32);
        view.lifecycle
            .extend(s.lifecycle.iter().map(|&event| LifecycleAt { step: t, event }));
        if let Some(event) = s.info.get("event") {
            let kind = event.get("kind").and_then(Value::as_str).unwrap_or("unknown");
            if kind != "nothing" {
                let object = event
                    .get("object")
                    .and_then(Value::as_u64)
                    .map(|i| i as usize)
                    .filter(|&i| arena_len.is_some_and(|len| i < len));
                let name = event.get("name").and_then(Value::as_str).map(String::from);
                view.events.push(EventAt {
                    step: t,
                    kind: kind.to_string(),
                    object,
                    name,
                });
            }
        }
        let tx = s.info.get("target_x_m").and_then(Value::as_f64);
        let ty = s.info.get("target_y_m").and_then(Value::as_f64);
        any_target |= tx.is_some() && ty.is_some();
        target.x.push(tx);
        target.y.push(ty);
        let Some(percept) = s.percept.as_ref() else { continue };
        let bad_row = |reason: String| TraceReadError {
            path: path.to_string(),
            line: s.line,
            reason,
        };
        for (c, channel) in layout.iter().enumerate() {
            let Some(value) = percept.pointer(&channel.pointer) else {
                continue;
            };
            let is_envelope = ear_rows.as_ref().is_none_or(|(e, _, _)| *e == c);
            match ears(value) {
                Some((left, right)) if is_envelope => {
                    if left.len() != right.len() {
                        return Err(bad_row(format!(
                            "step {t}: a percept of {} and {} bins: both ears hear the same bins",
                            left.len(),
                            right.len()
                        )));
                    }
                    let (_, l, r) = ear_rows.get_or_insert_with(|| (c, Rows::default(), Rows::default()));
                    l.push(t, &left).map_err(bad_row)?;
                    r.push(t, &right).map_err(bad_row)?;
                }
                _ => {
                    if let Some(row) = numbers(value) {
                        channel_rows[c]
                            .get_or_insert_with(Rows::default)
                            .push(t, &row)
                            .map_err(bad_row)?;
                    }
                }
            }
        }
    }
    if let Some((_, left, right)) = ear_rows {
        let ((bins, left), (_, right)) = (left.finish(n), right.finish(n));
        view.percept = Some(Ears { bins, left, right });
    }
    for (channel, rows) in layout.iter().zip(channel_rows) {
        if let Some(rows) = rows {
            let (bins, values) = rows.finish(n);
            view.channels.push(ChannelView {
                name: channel.name.clone(),
                description: channel.description.clone(),
                bins,
                values,
            });
        }
    }
    view.lifecycle
        .extend(episode.end.lifecycle.iter().map(|&event| LifecycleAt {
            step: n.saturating_sub(1),
            event,
        }));
    view.scores = any_scores.then_some(scores);
    view.target = any_target.then_some(target);
    Ok(view)
}

#[cfg(test)]
mod tests {
    use super::*;
    use brooks::trace::read::TraceReader;

    /// A trace of three loops written the way the runner writes one, with every field the page
    /// reads: percepts, cues (numbers and a flag), scores, rules, lifecycle, events, target.
    fn three_loop_trace() -> String {
        let mut lines = vec![
            r#"{"type":"episode","episode":4,"seed":99,"loops":["avoid","approach","dock"],"arbiter":"utility","label":"free text"}"#.to_string(),
            r#"{"type":"reset","episode":4,"info":{"pose":{"x_m":-1.0,"y_m":0.5,"heading_rad":0.25},"event":{"kind":"nothing"}}}"#.to_string(),
        ];
        let steps = [
            (
                2,
                r#"{"kind":"nothing"}"#,
                r#","percept":{"left":[0.1,0.2],"right":[0.3,0.4]}"#,
                r#""lifecycle":[{"loop":2,"kind":"activated"}],"#,
            ),
            (1, r#"{"kind":"collision","object":1}"#, r#""#, r#""#),
            (
                0,
                r#"{"kind":"boundary","name":"upper"}"#,
                r#","percept":{"left":[0.5,0.6],"right":[0.7,0.8]}"#,
                r#""lifecycle":[{"loop":2,"kind":"cancelled"},{"loop":0,"kind":"activated"}],"#,
            ),
        ];
        for (t, (driver, event, percept, lifecycle)) in steps.iter().enumerate() {
            let rule = if t == 1 { r#""rule":"too-close","# } else { "" };
            lines.push(format!(
                r#"{{"type":"step","episode":4,"step":{t}{percept},"cues":{{"iid_db":{t}.5,"onset_distance_m":1.25,"silent":{silent}}},"proposals":[{{"linear_m_s":1.0,"angular_rad_s":0.5}},{{"linear_m_s":2.0,"angular_rad_s":0.0}},{{"linear_m_s":0.25,"angular_rad_s":-0.5}}],"decision":{{"choice":{{"select":{driver}}},"reasons":{{{rule}"scores":[0.5,1.5,{t}.0],"kind":"utilities"}}}},"command":{{"linear_m_s":0.25,"angular_rad_s":-0.5}},{lifecycle}"reward":-0.5,"terminated":false,"truncated":false,"info":{{"pose":{{"x_m":{t}.125,"y_m":0.5,"heading_rad":0.1}},"event":{event},"target_x_m":3.0,"target_y_m":-2.0}}}}"#,
                silent = t == 1
            ));
        }
        lines.push(r#"{"type":"end","episode":4,"steps":3,"total_reward":-1.5,"terminated":true,"truncated":false,"lifecycle":[{"loop":0,"kind":"finished"}]}"#.to_string());
        lines.join("\n")
    }

    fn arena() -> ArenaView {
        ArenaView {
            classes: vec![ClassView {
                name: "plant".into(),
                contact_radius_m: 0.1,
                oriented: false,
                role: "obstacle",
                colour: None,
                shape: "disc",
            }],
            objects: vec![
                ObjectView {
                    x: 0.0,
                    y: 0.0,
                    class: 0,
                    orientation_deg: None,
                },
                ObjectView {
                    x: 1.0,
                    y: 0.0,
                    class: 0,
                    orientation_deg: Some(90.0),
                },
            ],
            view: Some(FieldOfView {
                range_m: 2.5,
                half_angle_deg: 45.0,
            }),
            target: None,
        }
    }

    fn view() -> EpisodeView {
        let text = three_loop_trace();
        let episode = TraceReader::new(text.as_bytes(), "t.jsonl").next().unwrap().unwrap();
        let rebuilt = Rebuilt {
            experiment: Some("demo".into()),
            arena: Some(arena()),
            ..Rebuilt::default()
        };
        episode_view("t.jsonl", 1, &episode, &rebuilt, plain_outcome(&episode)).unwrap()
    }

    #[test]
    fn every_field_of_a_three_loop_episode_is_converted() {
        let v = view();
        assert_eq!((v.trace, v.episode, v.seed, v.n), (1, 4, 99, 3));
        assert_eq!(v.loops, ["avoid", "approach", "dock"]);
        assert_eq!((v.arbiter.as_str(), v.experiment.as_deref()), ("utility", Some("demo")));
        assert_eq!(
            v.start,
            PoseView {
                x: -1.0,
                y: 0.5,
                heading: 0.25
            }
        );
        assert_eq!(v.x, [0.125, 1.125, 2.125]);
        assert_eq!(v.heading, [0.1; 3]);
        assert_eq!(v.driver, [2, 1, 0]);
        assert_eq!(v.command.linear, [0.25; 3]);
        assert_eq!(v.proposals.len(), 3);
        assert_eq!(v.proposals[1].linear, [2.0; 3]);
        assert_eq!(v.proposals[2].angular, [-0.5; 3]);
        let names: Vec<(&str, &str)> = v.cues.iter().map(|c| (c.name.as_str(), c.unit)).collect();
        assert_eq!(names, [("iid_db", "dB"), ("onset_distance_m", "m"), ("silent", "")]);
        assert_eq!(v.cues[0].values, [Some(0.5), Some(1.5), Some(2.5)]);
        assert_eq!(v.cues[2].values, [Some(0.0), Some(1.0), Some(0.0)]);
        assert_eq!(v.score_kind, ScoreKind::Utilities);
        let scores = v.scores.as_ref().unwrap();
        assert_eq!(scores.len(), 3);
        assert_eq!(scores[2], [Some(0.0), Some(1.0), Some(2.0)]);
        assert_eq!(v.rules.names, ["too-close"]);
        assert_eq!(v.rules.index, [-1, 0, -1]);
        assert_eq!(v.reward, [-0.5; 3]);
        let lifecycle: Vec<(usize, usize)> = v.lifecycle.iter().map(|l| (l.step, l.event.loop_index)).collect();
        assert_eq!(lifecycle, [(0, 2), (2, 2), (2, 0), (2, 0)]);
        assert_eq!(v.events.len(), 2);
        assert_eq!((v.events[0].kind.as_str(), v.events[0].object), ("collision", Some(1)));
        assert_eq!(
            (v.events[1].kind.as_str(), v.events[1].name.as_deref()),
            ("boundary", Some("upper"))
        );
        assert_eq!(v.target.as_ref().unwrap().x, [Some(3.0); 3]);
        let ears = v.percept.as_ref().unwrap();
        assert_eq!(ears.bins, 2);
        // Step 1 recorded no percept: its row is a gap, the others keep their places.
        assert_eq!(&ears.left[..2], [0.1, 0.2]);
        assert!(ears.left[2].is_nan() && ears.right[3].is_nan());
        assert_eq!(&ears.right[4..], [0.7, 0.8]);
        assert!(v.end.terminated && !v.end.truncated);
        assert_eq!(v.outcome, "terminated");
    }

    #[test]
    fn the_page_json_has_the_contract_keys_and_no_nan() {
        let json = serde_json::to_value(view()).unwrap();
        for key in [
            "trace",
            "episode",
            "seed",
            "arbiter",
            "experiment",
            "loops",
            "score_kind",
            "arena",
            "start",
            "n",
            "x",
            "y",
            "heading",
            "driver",
            "command",
            "proposals",
            "cues",
            "scores",
            "rules",
            "reward",
            "lifecycle",
            "events",
            "target",
            "percept",
            "channels",
            "end",
            "outcome",
            "arena_problem",
        ] {
            assert!(json.get(key).is_some(), "missing {key}");
        }
        assert_eq!(json["score_kind"], "utilities");
        assert_eq!(json["seed"], "99", "seeds go out whole, as strings");
        assert_eq!(
            json["lifecycle"][0],
            serde_json::json!({"step": 0, "loop": 2, "kind": "activated"})
        );
        // A gap in the waterfall is null, not NaN (which JSON cannot carry).
        assert!(json["percept"]["left"][2].is_null());
        assert_eq!(json["arena"]["view"]["half_angle_deg"], 45.0);
    }

    #[test]
    fn any_number_of_loops_gives_one_column_each() {
        for loops in 1..=9usize {
            let names: Vec<String> = (0..loops).map(|i| format!("\"l{i}\"")).collect();
            let proposals = vec![r#"{"linear_m_s":1.0,"angular_rad_s":0.0}"#; loops].join(",");
            let scores = vec!["1.0"; loops].join(",");
            let text = format!(
                "{}\n{}\n{}\n{}",
                format_args!(
                    r#"{{"type":"episode","episode":0,"seed":1,"loops":[{}],"arbiter":"a"}}"#,
                    names.join(",")
                ),
                r#"{"type":"reset","episode":0,"info":{"pose":{"x_m":0.0,"y_m":0.0,"heading_rad":0.0}}}"#,
                format_args!(
                    r#"{{"type":"step","episode":0,"step":0,"cues":[1.0,2.0],"proposals":[{proposals}],"decision":{{"choice":{{"select":{}}},"reasons":{{"scores":[{scores}],"kind":"q_values"}}}},"command":{{"linear_m_s":1.0,"angular_rad_s":0.0}},"reward":0.0,"terminated":false,"truncated":true,"info":{{"pose":{{"x_m":0.0,"y_m":0.0,"heading_rad":0.0}}}}}}"#,
                    loops - 1
                ),
                r#"{"type":"end","episode":0,"steps":1,"total_reward":0.0,"terminated":false,"truncated":true}"#,
            );
            let episode = TraceReader::new(text.as_bytes(), "t.jsonl").next().unwrap().unwrap();
            let v = episode_view("t.jsonl", 0, &episode, &Rebuilt::default(), plain_outcome(&episode)).unwrap();
            assert_eq!(v.proposals.len(), loops);
            assert_eq!(v.scores.as_ref().map(Vec::len), Some(loops));
            assert_eq!(v.driver, [loops as i64 - 1]);
            assert_eq!(
                v.cues.iter().map(|c| c.name.as_str()).collect::<Vec<_>>(),
                ["cue 0", "cue 1"]
            );
            assert_eq!(
                (v.outcome.as_str(), v.target.is_none(), v.percept.is_none()),
                ("truncated", true, true)
            );
        }
    }

    #[test]
    fn a_step_without_a_pose_is_an_error_at_its_line() {
        let text = three_loop_trace().replacen(r#""info":{"pose":{"x_m":1.125"#, r#""info":{"where":{"x_m":1.125"#, 1);
        let episode = TraceReader::new(text.as_bytes(), "t.jsonl").next().unwrap().unwrap();
        let err = episode_view("t.jsonl", 0, &episode, &Rebuilt::default(), String::new()).unwrap_err();
        assert_eq!(err.line, 4);
        assert!(err.reason.contains("info.pose"), "{err}");
    }

    #[test]
    fn percepts_of_another_width_are_an_error_at_their_line() {
        let text = three_loop_trace().replace(r#""left":[0.5,0.6],"right":[0.7,0.8]"#, r#""left":[0.5],"right":[0.7]"#);
        let episode = TraceReader::new(text.as_bytes(), "t.jsonl").next().unwrap().unwrap();
        let err = episode_view("t.jsonl", 0, &episode, &Rebuilt::default(), String::new()).unwrap_err();
        assert_eq!(err.line, 5);
        assert!(err.reason.contains("every step's has 2"), "{err}");
    }

    #[test]
    fn a_tasks_channels_are_read_where_it_says_the_envelope_and_a_spectrum() {
        // Docking's layout: the envelope nested, a spectrum beside it.
        let text = three_loop_trace()
            .replace(
                r#""percept":{"left":[0.1,0.2],"right":[0.3,0.4]}"#,
                r#""percept":{"envelope":{"left":[0.1,0.2],"right":[0.3,0.4]},"spectrum":{"onset_sample":3,"power":[1.0,2.0,4.0]}}"#,
            )
            .replace(
                r#""percept":{"left":[0.5,0.6],"right":[0.7,0.8]}"#,
                r#""percept":{"envelope":{"left":[0.5,0.6],"right":[0.7,0.8]},"spectrum":{"onset_sample":null,"power":[0.0,0.0,0.5]}}"#,
            );
        let episode = TraceReader::new(text.as_bytes(), "t.jsonl").next().unwrap().unwrap();
        let channel = |name: &str, pointer: &str| brooks_tasks::PerceptChannel {
            name: name.into(),
            pointer: pointer.into(),
            description: format!("the {name}"),
        };
        let rebuilt = Rebuilt {
            channels: vec![channel("envelope", "/envelope"), channel("spectrum", "/spectrum/power")],
            ..Rebuilt::default()
        };
        let v = episode_view("t.jsonl", 0, &episode, &rebuilt, String::new()).unwrap();
        let ears = v.percept.as_ref().unwrap();
        assert_eq!((ears.bins, &ears.left[..2]), (2, &[0.1f32, 0.2][..]));
        assert_eq!(v.channels.len(), 1);
        let spectrum = &v.channels[0];
        assert_eq!((spectrum.name.as_str(), spectrum.bins), ("spectrum", 3));
        assert_eq!(&spectrum.values[..3], [1.0, 2.0, 4.0]);
        assert!(
            spectrum.values[3..6].iter().all(|x| x.is_nan()),
            "step 1 has no percept"
        );
        assert_eq!(&spectrum.values[6..], [0.0, 0.0, 0.5]);
        // Read as the reference bat's (the envelope at the top), the same trace has no ears.
        let v = episode_view("t.jsonl", 0, &episode, &Rebuilt::default(), String::new()).unwrap();
        assert!(v.percept.is_none() && v.channels.is_empty());
    }

    #[test]
    fn ears_of_different_widths_are_an_error_at_their_line() {
        let text = three_loop_trace().replace(
            r#""left":[0.5,0.6],"right":[0.7,0.8]"#,
            r#""left":[0.5,0.6],"right":[0.7,0.8,0.9]"#,
        );
        let episode = TraceReader::new(text.as_bytes(), "t.jsonl").next().unwrap().unwrap();
        let err = episode_view("t.jsonl", 0, &episode, &Rebuilt::default(), String::new()).unwrap_err();
        assert_eq!(err.line, 5);
        assert!(err.reason.contains("a percept of 2 and 3 bins"), "{err}");
    }

    #[test]
    fn layer_activity_keeps_a_column_per_layer() {
        let text = three_loop_trace()
            .replace(
                r#""scores":[0.5,1.5,0.0],"kind":"utilities""#,
                r#""scores":[1.0,0.0],"kind":"layer_activity""#,
            )
            .replace(
                r#""scores":[0.5,1.5,1.0],"kind":"utilities""#,
                r#""scores":[1.0,0.0],"kind":"layer_activity""#,
            )
            .replace(
                r#""scores":[0.5,1.5,2.0],"kind":"utilities""#,
                r#""scores":[0.0,1.0],"kind":"layer_activity""#,
            );
        let episode = TraceReader::new(text.as_bytes(), "t.jsonl").next().unwrap().unwrap();
        let v = episode_view("t.jsonl", 0, &episode, &Rebuilt::default(), String::new()).unwrap();
        assert_eq!(v.score_kind, ScoreKind::LayerActivity);
        assert_eq!(
            v.scores.unwrap(),
            [
                vec![Some(1.0), Some(1.0), Some(0.0)],
                vec![Some(0.0), Some(0.0), Some(1.0)]
            ]
        );
    }

    #[test]
    fn units_follow_the_name_suffixes() {
        assert_eq!(unit_of("onset_distance_m"), "m");
        assert_eq!(unit_of("speed_m_s"), "m/s");
        assert_eq!(unit_of("iid_db"), "dB");
        assert_eq!(unit_of("bearing_deg"), "°");
        assert_eq!(unit_of("onset_bin"), "bin");
        assert_eq!(unit_of("silent"), "");
    }
}
