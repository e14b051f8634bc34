//! Rule arbiters: a user closure, or thresholds on named cues that a spec can hold.

use brooks::{Arbiter, ArbiterInput, CueFrame, Decision, Reasons, Rng};
use serde::{Deserialize, Serialize};
use std::borrow::Cow;
use thiserror::Error;

#[derive(Debug, Error, PartialEq)]
pub enum RuleError {
    #[error("rule `{rule}` reads cue `{cue}`, which this agent does not compute (it has {available:?})")]
    UnknownCue {
        rule: String,
        cue: String,
        available: Vec<&'static str>,
    },
}

/// A decision function: the selected loop and the name of the rule that fired.
pub type RuleFn<P, F> = Box<dyn FnMut(&ArbiterInput<'_, P, F>) -> (usize, Cow<'static, str>) + Send>;

/// An arbiter that applies a rule.
pub struct Rule<P, F> {
    name: Cow<'static, str>,
    rule: RuleFn<P, F>,
    loops_needed: usize,
}

impl<P, F> Rule<P, F> {
    /// A rule from a closure. `loops_needed` is the number of loops the closure may select
    /// (checked when the agent is assembled).
    pub fn from_fn(
        name: impl Into<Cow<'static, str>>,
        loops_needed: usize,
        rule: impl FnMut(&ArbiterInput<'_, P, F>) -> (usize, Cow<'static, str>) + Send + 'static,
    ) -> Self {
        Self {
            name: name.into(),
            rule: Box::new(rule),
            loops_needed,
        }
    }
}

/// `<` or `>`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Comparison {
    Below,
    Above,
}

/// "When cue `cue` is below/above `value`, select `then`" — as written in a spec.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Threshold {
    pub cue: String,
    pub when: Comparison,
    pub value: f64,
    /// Loop index to select.
    pub then: usize,
}

/// Thresholds tried in order; the first that holds selects its loop, else `otherwise`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThresholdSpec {
    pub name: String,
    pub thresholds: Vec<Threshold>,
    pub otherwise: usize,
}

impl<P, F: CueFrame + 'static> Rule<P, F> {
    /// A threshold rule; fails if it names a cue the frame does not have.
    pub fn thresholds(spec: ThresholdSpec) -> Result<Self, RuleError> {
        let mut resolved = Vec::with_capacity(spec.thresholds.len());
        for t in &spec.thresholds {
            let index = F::index_of(&t.cue).ok_or_else(|| RuleError::UnknownCue {
                rule: spec.name.clone(),
                cue: t.cue.clone(),
                available: F::NAMES.to_vec(),
            })?;
            let label: Cow<'static, str> = Cow::Owned(format!(
                "{} {} {}",
                t.cue,
                if t.when == Comparison::Below { "<" } else { ">" },
                t.value
            ));
            resolved.push((index, t.when, t.value, t.then, label));
        }
        let otherwise = spec.otherwise;
        let loops_needed = resolved
            .iter()
            .map(|r| r.3)
            .chain(std::iter::once(otherwise))
            .max()
            .unwrap_or(0)
            + 1;
        Ok(Self::from_fn(
            spec.name,
            loops_needed,
            move |input: &ArbiterInput<'_, P, F>| {
                for (index, when, value, then, label) in &resolved {
                    let x = input.cues.value(*index);
                    let holds = match when {
                        Comparison::Below => x < *value,
                        Comparison::Above => x > *value,
                    };
                    if holds {
                        return (*then, label.clone());
                    }
                }
                (otherwise, Cow::Borrowed("otherwise"))
            },
        ))
    }
}

impl<P, F> Arbiter<P, F> for Rule<P, F> {
    fn decide(&mut self, input: &ArbiterInput<'_, P, F>, _rng: &mut Rng) -> Decision {
        let (index, why) = (self.rule)(input);
        Decision::select(index.min(input.proposals.len().saturating_sub(1)), Reasons::rule(why))
    }

    fn name(&self) -> Cow<'static, str> {
        self.name.clone()
    }

    fn accepts(&self, loop_names: &[Cow<'static, str>]) -> Result<(), String> {
        if self.loops_needed <= loop_names.len() {
            Ok(())
        } else {
            Err(format!(
                "the rule selects up to loop {} but the agent has {}",
                self.loops_needed - 1,
                loop_names.len()
            ))
        }
    }
}
