//! A hand-coded baseline that reads only the echo: approach when the first echo is an
//! isolated short packet (what a pole gives: one specular packet a few bins long, then
//! silence), otherwise avoid (a plant gives a long train of overlapping packets).
//!
//! It uses no ground truth, so it is the fair non-learned comparison for the SEN. The onset
//! bin is read from the cue frame (`onset_bin`), the packet from the percept.

use brooks::{Arbiter, ArbiterInput, BinauralEnvelope, CueFrame, Decision, Reasons, Rng};
use serde::{Deserialize, Serialize};
use std::borrow::Cow;

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EchoRuleConfig {
    /// Longest run of loud bins from the onset that still looks like a pole (bins of
    /// 0.0708 m; a pole's main packet spans 2–3).
    pub max_packet_bins: usize,
    /// Onsets at or beyond this bin are ignored (nothing reliable heard).
    pub max_onset_bin: usize,
}

impl Default for EchoRuleConfig {
    fn default() -> Self {
        Self {
            max_packet_bins: 4,
            max_onset_bin: 36,
        }
    }
}

/// The echo-only rule arbiter over two loops named at construction (the bat's `avoid` and
/// `approach`), for any cue frame with an `onset_bin` cue (checked when the agent is
/// assembled).
#[derive(Clone, Debug)]
pub struct EchoRule {
    config: EchoRuleConfig,
    /// The loop that drives away from obstacles, and the one that drives toward the target.
    away: Cow<'static, str>,
    toward: Cow<'static, str>,
    /// Their indices among the agent's loops (names are fixed per agent, so this resolves
    /// once).
    resolved: Option<(usize, usize)>,
}

/// The cue the rule reads.
const ONSET_CUE: &str = "onset_bin";

impl EchoRule {
    /// The rule with `away` driving unless the echo looks like the target's, then `toward`.
    pub fn new(
        config: EchoRuleConfig,
        away: impl Into<Cow<'static, str>>,
        toward: impl Into<Cow<'static, str>>,
    ) -> Self {
        Self {
            config,
            away: away.into(),
            toward: toward.into(),
            resolved: None,
        }
    }

    /// Bins loud in either ear from `onset`, until the first quiet bin.
    pub fn packet_bins(percept: &BinauralEnvelope, onset: usize) -> usize {
        let loud =
            |i: usize| percept.left.get(i).is_some_and(|v| *v > 0.0) || percept.right.get(i).is_some_and(|v| *v > 0.0);
        (onset..percept.bins()).take_while(|&i| loud(i)).count()
    }
}

impl<F: CueFrame> Arbiter<BinauralEnvelope, F> for EchoRule {
    fn decide(&mut self, input: &ArbiterInput<'_, BinauralEnvelope, F>, _rng: &mut Rng) -> Decision {
        let (avoid, approach) = *self
            .resolved
            .get_or_insert_with(|| crate::loop_pair(input.loop_names, &self.away, &self.toward));
        let onset = F::index_of(ONSET_CUE).map_or(f64::NAN, |i| input.cues.value(i));
        if !(onset.is_finite() && onset >= 0.0) || onset as usize >= self.config.max_onset_bin {
            return Decision::select(avoid, Reasons::rule("nothing-near"));
        }
        let length = Self::packet_bins(input.percept, onset as usize);
        if length > 0 && length <= self.config.max_packet_bins {
            Decision::select(approach, Reasons::rule("isolated-packet"))
        } else {
            Decision::select(avoid, Reasons::rule("extended-echo"))
        }
    }

    fn name(&self) -> Cow<'static, str> {
        Cow::Borrowed("rule")
    }

    fn accepts(&self, loop_names: &[Cow<'static, str>]) -> Result<(), String> {
        F::index_of(ONSET_CUE).ok_or_else(|| format!("needs a cue called `{ONSET_CUE}`"))?;
        crate::require_loops(loop_names, [&self.away, &self.toward])
    }

    fn reset(&mut self) {
        self.resolved = None;
    }
}
