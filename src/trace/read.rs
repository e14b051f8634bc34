//! Reading JSON Lines traces back: episodes as they were recorded, checked line by line.
//!
//! A trace is outside input (a file a user hands a tool), so every way it can be wrong is a
//! [`TraceReadError`] naming the file and the line, never a panic: a line that is not JSON, a
//! line of an unknown type, a field missing, steps out of order, an episode cut off before its
//! `end` line, and traces of the format before the `reset` line existed.
//!
//! A tool that needs typed world info (an outcome labeller) deserialises a step's `info` with
//! [`RecordedStep::info_as`] and replays the episode into its labeller with
//! [`RecordedEpisode::label`]: the same verdict the battery gave while it flew the episode.

use super::{EpisodeEnd, EpisodeHeader, StepRecord, TraceLine};
use crate::arbiter::Decision;
use crate::battery::{Labeller, Verdict};
use crate::episode::EpisodeSummary;
use crate::lifecycle::LifecycleEvent;
use crate::motor::MotorCommand;
use serde::de::DeserializeOwned;
use serde::Deserialize;
use serde_json::Value;
use std::io::BufRead;
use thiserror::Error;

/// What is wrong with a trace, and where: `path:line: reason` (lines count from 1).
#[derive(Clone, Debug, PartialEq, Error)]
#[error("{path}:{line}: {reason}")]
pub struct TraceReadError {
    pub path: String,
    pub line: usize,
    pub reason: String,
}

/// One `step` line read back. Percept, cues and info stay JSON: their types belong to the
/// sensor, the cue extractor and the world that wrote them.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct RecordedStep {
    pub episode: u64,
    pub step: u64,
    #[serde(default)]
    pub percept: Option<Value>,
    pub cues: Value,
    pub proposals: Vec<MotorCommand>,
    pub decision: Decision,
    pub command: MotorCommand,
    #[serde(default)]
    pub lifecycle: Vec<LifecycleEvent>,
    pub reward: f64,
    pub terminated: bool,
    pub truncated: bool,
    pub info: Value,
    /// The line it was read from (1-based).
    #[serde(skip)]
    pub line: usize,
}

impl RecordedStep {
    /// The step's world info as the world's own type.
    pub fn info_as<I: DeserializeOwned>(&self, path: &str) -> Result<I, TraceReadError> {
        I::deserialize(&self.info).map_err(|e| TraceReadError {
            path: path.to_string(),
            line: self.line,
            reason: format!("step {}: info: {e}", self.step),
        })
    }
}

/// A `step` line as written, its percept read as `P`: JSON for a reader that keeps percepts,
/// skipped unread ([`serde::de::IgnoredAny`]) for one that does not (the bulk of a trace
/// recorded with percepts). Any field it does not know sends the line to the general path,
/// which reads it as before (extra fields are kept out of this fast one, not refused).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StepLine<P> {
    #[serde(rename = "type")]
    _type: serde::de::IgnoredAny,
    episode: u64,
    step: u64,
    #[serde(default)]
    percept: Option<P>,
    cues: Value,
    proposals: Vec<MotorCommand>,
    decision: Decision,
    command: MotorCommand,
    #[serde(default)]
    lifecycle: Vec<LifecycleEvent>,
    reward: f64,
    terminated: bool,
    truncated: bool,
    info: Value,
}

impl<P> StepLine<P> {
    fn recorded(self, percept: Option<Value>, line: usize) -> RecordedStep {
        RecordedStep {
            episode: self.episode,
            step: self.step,
            percept,
            cues: self.cues,
            proposals: self.proposals,
            decision: self.decision,
            command: self.command,
            lifecycle: self.lifecycle,
            reward: self.reward,
            terminated: self.terminated,
            truncated: self.truncated,
            info: self.info,
            line,
        }
    }
}

/// Only the `type` of a line, read first so that a step line is parsed once, straight into
/// its fields.
#[derive(Deserialize)]
struct LineType<'a> {
    #[serde(rename = "type", borrow)]
    kind: Option<std::borrow::Cow<'a, str>>,
}

/// A line read: a step, or any other line of the trace. Steps are nearly every line, so the
/// step is held inline rather than boxed (a box would be one more allocation per line).
#[allow(clippy::large_enum_variant)]
enum Line {
    Step(RecordedStep),
    Other(TraceLine),
}

/// A serde error of one line without its " at line 1 column N" (serde counts the line as line
/// 1; the reader gives the file's line).
fn without_position(e: &serde_json::Error) -> String {
    let message = e.to_string();
    message
        .rsplit_once(" at line ")
        .map_or(message.as_str(), |(m, _)| m)
        .to_string()
}

/// One episode, from its `episode` line to its `end` line.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordedEpisode {
    pub header: EpisodeHeader,
    /// The world's info at reset (the start pose).
    pub reset: Value,
    pub steps: Vec<RecordedStep>,
    pub end: EpisodeEnd,
    /// The lines of its header, its reset and its end (1-based).
    pub header_line: usize,
    pub reset_line: usize,
    pub end_line: usize,
}

impl RecordedEpisode {
    /// Replay the recorded episode into `labeller` and return its verdict, as the battery's
    /// labeller gave it while the episode ran (it sees the same reset, records and end).
    pub fn label<I, L>(&self, path: &str, labeller: &mut L) -> Result<Verdict<L::Outcome>, TraceReadError>
    where
        I: DeserializeOwned,
        L: Labeller<Value, Value, I>,
    {
        let sink_error = |line: usize, e: super::TraceError| TraceReadError {
            path: path.to_string(),
            line,
            reason: format!("labeller: {e}"),
        };
        let at_reset: I = I::deserialize(&self.reset).map_err(|e| TraceReadError {
            path: path.to_string(),
            line: self.reset_line,
            reason: format!("reset info: {e}"),
        })?;
        labeller
            .begin_episode(&self.header)
            .map_err(|e| sink_error(self.header_line, e))?;
        labeller
            .reset(self.header.episode, &at_reset)
            .map_err(|e| sink_error(self.reset_line, e))?;
        let mut last_info = at_reset;
        for s in &self.steps {
            let info: I = s.info_as(path)?;
            let record = StepRecord {
                episode: s.episode,
                step: s.step,
                percept: s.percept.as_ref(),
                cues: &s.cues,
                proposals: &s.proposals,
                decision: &s.decision,
                command: s.command,
                lifecycle: &s.lifecycle,
                reward: s.reward,
                terminated: s.terminated,
                truncated: s.truncated,
                info: &info,
            };
            labeller.record(&record).map_err(|e| sink_error(s.line, e))?;
            last_info = info;
        }
        labeller
            .end_episode(&self.end)
            .map_err(|e| sink_error(self.end_line, e))?;
        Ok(labeller.outcome(&EpisodeSummary {
            end: self.end.clone(),
            last_info,
        }))
    }
}

/// Reads episodes one at a time from JSON Lines, checking each line as it goes.
///
/// ```
/// use brooks::trace::read::TraceReader;
///
/// let trace = r#"{"type":"episode","episode":0,"seed":7,"loops":["avoid"],"arbiter":"fixed"}
/// {"type":"reset","episode":0,"info":{"pose":{"x_m":0.0,"y_m":0.0,"heading_rad":0.0}}}
/// {"type":"step","episode":0,"step":0,"cues":{},"proposals":[{"linear_m_s":1.0,"angular_rad_s":0.0}],"decision":{"choice":{"select":0},"reasons":{}},"command":{"linear_m_s":1.0,"angular_rad_s":0.0},"reward":0.0,"terminated":true,"truncated":false,"info":{}}
/// {"type":"end","episode":0,"steps":1,"total_reward":0.0,"terminated":true,"truncated":false}
/// "#;
/// let episodes: Vec<_> = TraceReader::new(trace.as_bytes(), "demo.jsonl").collect::<Result<_, _>>()?;
/// assert_eq!(episodes[0].steps.len(), 1);
///
/// // Cut off before its end: an error that names the file and the line.
/// let cut: String = trace.lines().take(3).collect::<Vec<_>>().join("\n");
/// let err = TraceReader::new(cut.as_bytes(), "cut.jsonl").next().unwrap().unwrap_err();
/// assert!(err.to_string().starts_with("cut.jsonl:3: "), "{err}");
/// # Ok::<(), brooks::trace::read::TraceReadError>(())
/// ```
pub struct TraceReader<R> {
    input: R,
    path: String,
    /// Lines read so far (the last line read is this one, 1-based).
    line: usize,
    /// Bytes consumed so far.
    offset: u64,
    buffer: String,
    done: bool,
    /// Read the steps' percepts (else they are skipped, unread, and `None`).
    percepts: bool,
}

impl<R: BufRead> TraceReader<R> {
    pub fn new(input: R, path: impl Into<String>) -> Self {
        Self::at(input, path, 0, 0)
    }

    /// A reader whose input starts after `line` lines and `offset` bytes of the file (to read
    /// one episode from where [`TraceReader::position`] said it begins).
    pub fn at(input: R, path: impl Into<String>, line: usize, offset: u64) -> Self {
        Self {
            input,
            path: path.into(),
            line,
            offset,
            buffer: String::new(),
            done: false,
            percepts: true,
        }
    }

    /// A reader that skips every step's percept unread (its steps' `percept` is `None`): an
    /// index of a trace recorded with percepts reads a fraction of it.
    pub fn skip_percepts(mut self) -> Self {
        self.percepts = false;
        self
    }

    /// Where the next line starts: (lines read so far, bytes read so far).
    pub fn position(&self) -> (usize, u64) {
        (self.line, self.offset)
    }

    fn error(&self, line: usize, reason: impl Into<String>) -> TraceReadError {
        TraceReadError {
            path: self.path.clone(),
            line,
            reason: reason.into(),
        }
    }

    /// The next non-blank line, parsed; `None` at the end of the input. Where a step may come
    /// (`steps`), a step line is read once, straight into its fields; any other line, and any
    /// step line that path does not take, is read as JSON first, so that its errors say what
    /// they always said. Skipped percepts are not read, so a number out of range inside one
    /// is not seen.
    fn next_line(&mut self, steps: bool) -> Result<Option<(usize, Line)>, TraceReadError> {
        loop {
            self.buffer.clear();
            let read = self
                .input
                .read_line(&mut self.buffer)
                .map_err(|e| self.error(self.line + 1, format!("cannot read: {e}")))?;
            if read == 0 {
                return Ok(None);
            }
            self.line += 1;
            self.offset += read as u64;
            let text = self.buffer.trim();
            if text.is_empty() {
                continue;
            }
            let not_json = |e: serde_json::Error| {
                format!(
                    "not a JSON line ({}, column {}); is the file cut off?",
                    without_position(&e),
                    e.column()
                )
            };
            let is_step = steps
                && text.starts_with('{')
                && matches!(serde_json::from_str::<LineType<'_>>(text), Ok(LineType { kind: Some(k) }) if k == "step");
            if is_step {
                let fast = if self.percepts {
                    serde_json::from_str::<StepLine<Value>>(text).ok().map(|mut s| {
                        let percept = s.percept.take();
                        s.recorded(percept, self.line)
                    })
                } else {
                    serde_json::from_str::<StepLine<serde::de::IgnoredAny>>(text)
                        .ok()
                        .map(|s| s.recorded(None, self.line))
                };
                if let Some(step) = fast {
                    return Ok(Some((self.line, Line::Step(step))));
                }
            }
            let value: Value = serde_json::from_str(text).map_err(|e| self.error(self.line, not_json(e)))?;
            let parsed =
                TraceLine::deserialize(&value).map_err(|e| self.error(self.line, describe_line_error(&value, e)))?;
            if let (true, TraceLine::Step(_)) = (steps, &parsed) {
                let mut step =
                    RecordedStep::deserialize(&value).map_err(|e| self.error(self.line, format!("step line: {e}")))?;
                step.line = self.line;
                if !self.percepts {
                    step.percept = None;
                }
                return Ok(Some((self.line, Line::Step(step))));
            }
            return Ok(Some((self.line, Line::Other(parsed))));
        }
    }

    /// The next episode, checked: `None` once the input ends between episodes. After an error
    /// it reads nothing more: what follows a bad line is not trustworthy.
    pub fn next_episode(&mut self) -> Result<Option<RecordedEpisode>, TraceReadError> {
        if self.done {
            return Ok(None);
        }
        let next = self.read_episode();
        self.done |= next.is_err();
        next
    }

    fn read_episode(&mut self) -> Result<Option<RecordedEpisode>, TraceReadError> {
        let Some((header_line, first)) = self.next_line(false)? else {
            self.done = true;
            return Ok(None);
        };
        let Line::Other(TraceLine::Episode(header)) = first else {
            return Err(self.error(header_line, "expected an `episode` line to start an episode"));
        };
        let ep = header.episode;
        let cut_off = |me: &Self| {
            me.error(
                me.line,
                format!("the trace ends inside episode {ep} (no `end` line): it is truncated"),
            )
        };
        let (reset_line, reset) = match self.next_line(false)? {
            Some((line, Line::Other(TraceLine::Reset { episode, info }))) if episode == ep => (line, info),
            Some((line, Line::Other(TraceLine::Reset { episode, .. }))) => {
                return Err(self.error(line, format!("reset of episode {episode} inside episode {ep}")))
            }
            Some((line, _)) => {
                return Err(self.error(
                    line,
                    format!(
                        "episode {ep} has no `reset` line after its header: the trace is of an older \
                         format; record it again with this version of brooks"
                    ),
                ))
            }
            None => return Err(cut_off(self)),
        };
        let mut steps = Vec::new();
        loop {
            let Some((line, parsed)) = self.next_line(true)? else {
                return Err(cut_off(self));
            };
            match parsed {
                // Where steps come, `next_line` reads every step line as one.
                Line::Other(TraceLine::Step(_)) => return Err(self.error(line, "a step line not read as a step")),
                Line::Step(step) => {
                    if step.episode != ep {
                        return Err(self.error(line, format!("a step of episode {} inside episode {ep}", step.episode)));
                    }
                    if let Some(reason) = loop_index_problem(&step, header.loops.len()) {
                        return Err(self.error(line, reason));
                    }
                    if step.step != steps.len() as u64 {
                        return Err(self.error(
                            line,
                            format!(
                                "step {} where step {} was due: a line is missing",
                                step.step,
                                steps.len()
                            ),
                        ));
                    }
                    steps.push(step);
                }
                Line::Other(TraceLine::End(end)) => {
                    if end.episode != ep {
                        return Err(self.error(line, format!("the end of episode {} inside episode {ep}", end.episode)));
                    }
                    if end.steps != steps.len() as u64 {
                        return Err(self.error(
                            line,
                            format!("the end counts {} steps but the episode has {}", end.steps, steps.len()),
                        ));
                    }
                    return Ok(Some(RecordedEpisode {
                        header,
                        reset,
                        steps,
                        end,
                        header_line,
                        reset_line,
                        end_line: line,
                    }));
                }
                Line::Other(TraceLine::Episode(h)) => {
                    return Err(self.error(
                        line,
                        format!(
                            "episode {} starts before episode {ep} ended: the trace is truncated",
                            h.episode
                        ),
                    ))
                }
                Line::Other(TraceLine::Reset { .. }) => {
                    return Err(self.error(line, format!("a second `reset` in episode {ep}")))
                }
            }
        }
    }
}

impl<R: BufRead> Iterator for TraceReader<R> {
    type Item = Result<RecordedEpisode, TraceReadError>;

    fn next(&mut self) -> Option<Self::Item> {
        self.next_episode().transpose()
    }
}

/// Whether a step names loops the header does not have (one proposal per loop, a selected
/// loop and lifecycle events among them).
fn loop_index_problem(step: &RecordedStep, loops: usize) -> Option<String> {
    if step.proposals.len() != loops {
        return Some(format!(
            "{} proposals for the header's {loops} loops",
            step.proposals.len()
        ));
    }
    if let Some(i) = step.decision.selected().filter(|&i| i >= loops) {
        return Some(format!("the arbiter selected loop {i} of {loops}"));
    }
    step.lifecycle
        .iter()
        .find(|e| e.loop_index >= loops)
        .map(|e| format!("a lifecycle event of loop {} of {loops}", e.loop_index))
}

/// Why a JSON line is not a trace line, in the reader's terms.
fn describe_line_error(value: &Value, e: serde_json::Error) -> String {
    match value.get("type").and_then(Value::as_str) {
        None => "a JSON line without a `type`: not a brooks trace".to_string(),
        Some(t @ ("episode" | "reset" | "step" | "end")) => format!("`{t}` line: {e}"),
        Some(t) => format!("unknown line type `{t}` (expected episode, reset, step or end)"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const HEADER: &str = r#"{"type":"episode","episode":0,"seed":7,"loops":["a","b","c"],"arbiter":"x"}"#;
    const RESET: &str = r#"{"type":"reset","episode":0,"info":{"pose":{"x_m":0.0,"y_m":0.0,"heading_rad":0.0}}}"#;

    fn step(t: u64) -> String {
        format!(
            r#"{{"type":"step","episode":0,"step":{t},"cues":{{"d_m":1.5}},"proposals":[{{"linear_m_s":1.0,"angular_rad_s":0.0}},{{"linear_m_s":1.0,"angular_rad_s":0.5}},{{"linear_m_s":0.5,"angular_rad_s":0.0}}],"decision":{{"choice":{{"select":2}},"reasons":{{"scores":[0.1,0.2,0.3],"kind":"q_values"}}}},"command":{{"linear_m_s":0.5,"angular_rad_s":0.0}},"reward":0.5,"terminated":false,"truncated":false,"info":{{"pose":{{"x_m":{t}.0,"y_m":0.0,"heading_rad":0.0}}}}}}"#
        )
    }

    fn end(steps: u64) -> String {
        format!(
            r#"{{"type":"end","episode":0,"steps":{steps},"total_reward":1.0,"terminated":false,"truncated":true}}"#
        )
    }

    fn trace(steps: u64) -> Vec<String> {
        let mut lines = vec![HEADER.to_string(), RESET.to_string()];
        lines.extend((0..steps).map(step));
        lines.push(end(steps));
        lines
    }

    fn read(lines: &[String]) -> Result<Vec<RecordedEpisode>, TraceReadError> {
        let text = lines.join("\n");
        TraceReader::new(text.as_bytes(), "t.jsonl").collect()
    }

    #[test]
    fn a_whole_episode_reads_back_with_its_lines() {
        let episodes = read(&trace(3)).unwrap();
        let e = &episodes[0];
        assert_eq!((e.header_line, e.reset_line, e.end_line), (1, 2, 6));
        assert_eq!(e.steps.iter().map(|s| s.line).collect::<Vec<_>>(), vec![3, 4, 5]);
        assert_eq!(e.steps[2].decision.selected(), Some(2));
        assert_eq!(e.steps[1].info["pose"]["x_m"], 1.0);
        assert!(e.end.truncated);
    }

    #[test]
    fn a_truncated_trace_names_its_last_line() {
        let mut lines = trace(3);
        lines.pop();
        let err = read(&lines).unwrap_err();
        assert_eq!(err.line, 5);
        assert!(err.reason.contains("truncated"), "{err}");
        // Cut in the middle of a line: that line is not JSON.
        let mut lines = trace(3);
        lines[4].truncate(40);
        let err = read(&lines).unwrap_err();
        assert_eq!((err.path.as_str(), err.line), ("t.jsonl", 5));
        assert!(err.reason.contains("not a JSON line"), "{err}");
    }

    #[test]
    fn a_missing_field_is_named() {
        let mut lines = trace(2);
        lines[3] = lines[3].replace(r#""reward":0.5,"#, "");
        let err = read(&lines).unwrap_err();
        assert_eq!(err.line, 4);
        assert!(err.reason.contains("missing field `reward`"), "{err}");
    }

    /// The first error of `lines`, read keeping percepts and skipping them.
    fn both_errors(lines: &[String]) -> (TraceReadError, TraceReadError) {
        let text = lines.join("\n");
        let first = |reader: TraceReader<&[u8]>| reader.collect::<Result<Vec<_>, _>>().unwrap_err();
        (
            first(TraceReader::new(text.as_bytes(), "t.jsonl")),
            first(TraceReader::new(text.as_bytes(), "t.jsonl").skip_percepts()),
        )
    }

    #[test]
    fn step_lines_read_in_one_pass_give_the_errors_they_always_gave() {
        let with = |i: usize, line: &str| {
            let mut lines = trace(2);
            lines[i] = line.to_string();
            lines
        };
        let cases: [(Vec<String>, usize, &str); 6] = [
            // A step where the header or the reset should be is judged by its place.
            (with(0, &step(0)), 1, "expected an `episode` line to start an episode"),
            (with(1, &step(0)), 2, "has no `reset` line after its header"),
            // Not an object, a field missing, a number JSON cannot hold in a field it does not know.
            (
                with(2, r#"["step",0]"#),
                3,
                "a JSON line without a `type`: not a brooks trace",
            ),
            (
                with(2, &step(0).replace(r#""reward":0.5,"#, "")),
                3,
                "step line: missing field `reward`",
            ),
            (
                with(
                    2,
                    &step(0).replace(r#""reward":0.5,"#, r#""reward":0.5,"extra":1e400,"#),
                ),
                3,
                "number out of range",
            ),
            (
                with(2, &step(0).replace(r#""reward":0.5,"#, r#""reward":"x","#)),
                3,
                "step line: invalid type",
            ),
        ];
        for (lines, line, reason) in cases {
            for err in <[TraceReadError; 2]>::from(both_errors(&lines)) {
                assert_eq!(err.line, line, "{err}");
                assert!(err.reason.contains(reason), "{err} (wanted {reason})");
            }
        }
        // A key given twice is read as JSON reads it, the last one kept.
        let mut lines = trace(2);
        lines[2] = step(0).replace(r#""reward":0.5,"#, r#""reward":9.0,"reward":0.5,"#);
        let episodes = read(&lines).unwrap();
        assert_eq!(episodes[0].steps[0].reward, 0.5);
        // Skipped, a percept is not read: a reader that skips it sees the same episode without it.
        let mut lines = trace(2);
        lines[2] = step(0).replace(r#""step":0,"#, r#""step":0,"percept":{"left":[1.0],"right":[2.0]},"#);
        let text = lines.join("\n");
        let kept: Vec<_> = TraceReader::new(text.as_bytes(), "t.jsonl")
            .collect::<Result<_, _>>()
            .unwrap();
        let skipped: Vec<_> = TraceReader::new(text.as_bytes(), "t.jsonl")
            .skip_percepts()
            .collect::<Result<_, _>>()
            .unwrap();
        assert!(kept[0].steps[0].percept.is_some() && skipped[0].steps[0].percept.is_none());
        assert_eq!(kept[0].steps[1], skipped[0].steps[1]);
        // …and so does not see a fault inside it, which the reader that keeps it refuses.
        let mut lines = trace(2);
        lines[2] = step(0).replace(r#""step":0,"#, r#""step":0,"percept":{"left":[1e400],"right":[2.0]},"#);
        let (kept, _) = both_errors(&[lines.clone(), vec![step(9)]].concat());
        assert!(kept.line == 3 && kept.reason.contains("number out of range"), "{kept}");
        assert!(TraceReader::new(lines.join("\n").as_bytes(), "t.jsonl")
            .skip_percepts()
            .collect::<Result<Vec<_>, _>>()
            .is_ok());
    }

    #[test]
    fn the_format_before_reset_lines_is_recognised() {
        let mut lines = trace(2);
        lines.remove(1);
        let err = read(&lines).unwrap_err();
        assert_eq!(err.line, 2);
        assert!(err.reason.contains("older format"), "{err}");
    }

    #[test]
    fn missing_and_foreign_lines_are_errors() {
        let mut lines = trace(3);
        lines.remove(3);
        assert!(read(&lines).unwrap_err().reason.contains("a line is missing"));
        let mut lines = trace(1);
        lines.insert(2, r#"{"type":"frame","x":1}"#.to_string());
        assert!(read(&lines).unwrap_err().reason.contains("unknown line type `frame`"));
        let mut lines = trace(1);
        lines.insert(2, r#"{"x":1}"#.to_string());
        assert!(read(&lines).unwrap_err().reason.contains("without a `type`"));
    }

    #[test]
    fn steps_naming_loops_the_header_lacks_are_errors() {
        let mut lines = trace(1);
        lines[2] = lines[2].replace(r#""select":2"#, r#""select":3"#);
        assert!(read(&lines).unwrap_err().reason.contains("selected loop 3 of 3"));
        let mut lines = trace(1);
        lines[2] = lines[2].replace(r#",{"linear_m_s":0.5,"angular_rad_s":0.0}],"#, "],");
        assert!(read(&lines)
            .unwrap_err()
            .reason
            .contains("2 proposals for the header's 3 loops"));
    }

    #[test]
    fn episodes_follow_one_another_and_positions_resume_reading() {
        let mut lines = trace(2);
        let second: Vec<String> = trace(1)
            .iter()
            .map(|l| l.replace(r#""episode":0"#, r#""episode":1"#))
            .collect();
        lines.extend(second);
        let text = lines.join("\n") + "\n";
        let mut reader = TraceReader::new(text.as_bytes(), "t.jsonl");
        assert_eq!(reader.next_episode().unwrap().unwrap().header.episode, 0);
        let (line, offset) = reader.position();
        let rest = &text.as_bytes()[offset as usize..];
        let again = TraceReader::at(rest, "t.jsonl", line, offset)
            .next_episode()
            .unwrap()
            .unwrap();
        assert_eq!((again.header.episode, again.header_line), (1, 6));
        assert!(reader.next_episode().unwrap().is_some());
        assert!(reader.next_episode().unwrap().is_none());
    }

    proptest! {
        /// Whatever a file holds, the reader returns episodes or an error that names a line of
        /// the file; it never panics.
        #[test]
        fn any_damage_is_an_error_at_a_line_of_the_file(cut in 0usize..2000, junk in "[ -~]{0,12}", at in 0usize..8) {
            let mut lines = trace(4);
            let at = at.min(lines.len() - 1);
            let place = lines[at].len().min(cut % 300);
            lines[at].insert_str(place, &junk);
            let mut text = lines.join("\n");
            text.truncate(cut.min(text.len()));
            let total = text.lines().count();
            if let Err(e) = TraceReader::new(text.as_bytes(), "t.jsonl").collect::<Result<Vec<_>, _>>() {
                prop_assert!(e.line >= 1 && e.line <= total.max(1), "{e}");
            }
        }
    }
}
