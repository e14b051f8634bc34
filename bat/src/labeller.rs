//! The labeller of the reference protocols (docs/reference-model.md §5.8): the paper's bat's
//! own, which reads EchoVR's step info. Its rules (labels, thresholds, the counting of rates)
//! are data in `brooks_worlds::outcome`, where any tool reads recorded outcomes; the labeller
//! is here, with the bat, so that the world's crate does not depend on its own labels' reader.

use brooks::battery::{Labeller, Verdict};
use brooks::trace::{StepRecord, TraceError};
use brooks::{EpisodeSummary, Event, TraceSink};
use brooks_worlds::echo_vr::EchoInfo;
use brooks_worlds::outcome::{is_success, label, Ending, ForagingEpisode, LabelRules, TrackSample};

/// The labeller of the reference protocols (§5.8): it records the track while the episode
/// runs and labels the episode at its end; it discards time-outs when the protocol re-draws
/// them and failures when it keeps successes only.
#[derive(Clone, Debug)]
pub struct ForagingLabeller {
    rules: LabelRules,
    redraw_timeouts: bool,
    successes_only: bool,
    track: Vec<TrackSample>,
    last: Option<TrackSample>,
}

impl ForagingLabeller {
    pub fn new(rules: LabelRules, redraw_timeouts: bool, successes_only: bool) -> Self {
        Self {
            rules,
            redraw_timeouts,
            successes_only,
            track: Vec::new(),
            last: None,
        }
    }

    /// The thresholds it labels by.
    pub fn rules(&self) -> &LabelRules {
        &self.rules
    }

    fn sample(info: &EchoInfo) -> TrackSample {
        TrackSample {
            pose: info.pose,
            target_distance_m: info.target_distance_m(),
            target_azimuth_deg: info.target_azimuth_deg(),
        }
    }
}

impl<P, F> TraceSink<P, F, EchoInfo> for ForagingLabeller {
    fn reset(&mut self, _episode: u64, info: &EchoInfo) -> Result<(), TraceError> {
        self.track.clear();
        self.last = None;
        self.track.push(Self::sample(info));
        Ok(())
    }

    fn record(&mut self, r: &StepRecord<'_, P, F, EchoInfo>) -> Result<(), TraceError> {
        // The track holds the state before each action: every step's info but the last.
        if let Some(prev) = self.last.take() {
            self.track.push(prev);
        }
        self.last = Some(Self::sample(r.info));
        Ok(())
    }
}

impl<P, F> Labeller<P, F, EchoInfo> for ForagingLabeller {
    type Outcome = ForagingEpisode;

    fn outcome(&mut self, summary: &EpisodeSummary<EchoInfo>) -> Verdict<ForagingEpisode> {
        let info = &summary.last_info;
        let ending = match (&info.event, info.contact_azimuth_deg) {
            (_, Some(azimuth_deg)) => Ending::FoodContact { azimuth_deg },
            (Event::Collision { .. }, _) => Ending::Collision,
            _ => Ending::Other,
        };
        let timed_out = summary.end.truncated;
        if (timed_out && self.redraw_timeouts) || (self.successes_only && !is_success(&self.rules, ending)) {
            return Verdict::Discard;
        }
        Verdict::Keep(ForagingEpisode {
            outcome: label(&self.rules, &self.track, ending),
            ending,
            timed_out,
            captures: info.level,
            track: std::mem::take(&mut self.track),
        })
    }
}
