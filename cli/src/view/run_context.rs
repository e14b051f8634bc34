//! What the run label of a trace's header lets the viewer rebuild through the bat library: the
//! experiment's name, its arena (objects by class, the field of view) and its protocol's
//! labeller, which labels each recorded episode as the battery did while it flew it.
//!
//! A trace without such a label (a toy world's, a user's own runner's) is still viewed: without
//! an arena, and with the plain outcome (terminated, truncated, the loop ending).

use super::page::{plain_outcome, ArenaView, ClassView, FieldOfView, ObjectView};
use brooks::battery::{EpisodeOutcome, Verdict};
use brooks::trace::read::{RecordedEpisode, TraceReadError};
use brooks_bat::experiments::RunLabel;
use brooks_bat::Bat;
use brooks_worlds::echo_vr::EchoInfo;
use brooks_worlds::outcome::ForagingLabeller;

#[derive(Clone, Debug, Default)]
pub struct RunContext {
    pub experiment: Option<String>,
    pub arena: Option<ArenaView>,
    labeller: Option<ForagingLabeller>,
}

impl RunContext {
    /// Rebuild what `label` (a header's `label`) names; what cannot be rebuilt is left out,
    /// with a warning for a label that names a run brooks should know.
    pub fn of_label(label: &str, path: &str) -> Self {
        let Ok(run) = RunLabel::parse(label) else {
            return Self::default();
        };
        let mut context = Self {
            experiment: Some(run.experiment.clone()),
            ..Self::default()
        };
        let built = (|| -> Result<(ArenaView, Option<ForagingLabeller>), Box<dyn std::error::Error>> {
            let spec = run.experiment_spec(&format!("{} (from {path})", run.experiment))?;
            let bat = Bat::reference()?;
            let world = bat.world_of(&spec)?;
            let classes = &bat.catalog.classes;
            let arena = ArenaView {
                classes: classes
                    .iter()
                    .map(|(_, c)| ClassView {
                        name: c.name.clone(),
                        contact_radius_m: c.contact_radius_m,
                        oriented: c.is_oriented(),
                    })
                    .collect(),
                objects: world
                    .arena
                    .objects
                    .iter()
                    .map(|o| ObjectView {
                        x: o.position.x,
                        y: o.position.y,
                        class: o.class.index(),
                        orientation_deg: o.orientation_deg,
                    })
                    .collect(),
                view: Some(FieldOfView {
                    range_m: spec.synthesis.view.range_m,
                    half_angle_deg: spec.synthesis.view.half_angle_deg,
                }),
            };
            Ok((arena, bat.labeller(&spec).ok()))
        })();
        match built {
            Ok((arena, labeller)) => {
                context.arena = Some(arena);
                context.labeller = labeller;
            }
            Err(e) => tracing::warn!(
                "{path}: the run of experiment `{}` cannot be rebuilt ({e}); showing it without its arena and labels",
                run.experiment
            ),
        }
        context
    }

    /// The episode's outcome: its protocol's label, else how it ended.
    pub fn outcome(&self, path: &str, episode: &RecordedEpisode) -> Result<String, TraceReadError> {
        let Some(labeller) = &self.labeller else {
            return Ok(plain_outcome(episode));
        };
        let mut labeller = labeller.clone();
        Ok(match episode.label::<EchoInfo, _>(path, &mut labeller)? {
            Verdict::Keep(outcome) => outcome.label().to_string(),
            Verdict::Discard => "discarded by the protocol".to_string(),
        })
    }
}
