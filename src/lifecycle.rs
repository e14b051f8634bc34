//! The loop lifecycle, owned by the framework (after py_trees' `initialise`/`terminate` and
//! big-brain's explicit `Cancelled`).
//!
//! Every loop proposes a command every step, whether it drives or not, so that fusion
//! arbiters can weigh all proposals and every loop's random stream advances identically
//! whatever the arbiter chose. *Driving* is what the lifecycle tracks.

use serde::{Deserialize, Serialize};
use smallvec::SmallVec;

/// Whether a loop's command reaches the body.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LoopStatus {
    /// Proposes, but its command is not executed. A loop must not assume its previous
    /// proposal was executed while inactive.
    Inactive,
    /// Its command (alone, or fused with others) drives the body.
    Active,
}

/// A transition, delivered to the loop and written to the trace.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LifecycleKind {
    /// The loop starts driving this step. Obliges the loop to (re)initialise any state that
    /// assumes it is in control (integrators, timers).
    Activated,
    /// Another loop took over before this one finished. Obliges the loop to drop its plans:
    /// it will not be told again and its next activation starts fresh.
    Cancelled,
    /// The episode ended while this loop drove. Obliges nothing more than cleanup.
    Finished,
    /// The loop said, while it drove, that it reached its goal (a docking loop: docked). Its
    /// work is done: it is inactive after this step, and starts fresh if chosen again. A task
    /// may end the episode on it (`specs/semantics.md`, rule 5b).
    Succeeded,
    /// The loop said, while it drove, that it cannot reach its goal. As for `Succeeded`.
    Failed,
}

/// How a loop ends its work ([`crate::BehaviorContext::succeed`], [`crate::BehaviorContext::fail`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LoopEnding {
    Succeeded,
    Failed,
}

impl LoopEnding {
    /// The lifecycle event that traces this ending.
    pub fn kind(self) -> LifecycleKind {
        match self {
            Self::Succeeded => LifecycleKind::Succeeded,
            Self::Failed => LifecycleKind::Failed,
        }
    }
}

impl LifecycleKind {
    /// The loop's own ending, for `Succeeded` and `Failed`.
    pub fn ending(self) -> Option<LoopEnding> {
        match self {
            Self::Succeeded => Some(LoopEnding::Succeeded),
            Self::Failed => Some(LoopEnding::Failed),
            _ => None,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct LifecycleEvent {
    #[serde(rename = "loop")]
    pub loop_index: usize,
    pub kind: LifecycleKind,
}

/// The statuses of an agent's loops and the events of the current step.
#[derive(Clone, Debug)]
pub struct Lifecycle {
    status: Vec<LoopStatus>,
    events: SmallVec<[LifecycleEvent; 4]>,
}

impl Lifecycle {
    pub fn new(loops: usize) -> Self {
        Self {
            status: vec![LoopStatus::Inactive; loops],
            events: SmallVec::new(),
        }
    }

    pub fn reset(&mut self) {
        self.status.iter_mut().for_each(|s| *s = LoopStatus::Inactive);
        self.events.clear();
    }

    pub fn status(&self) -> &[LoopStatus] {
        &self.status
    }

    /// Events of the last transition.
    pub fn events(&self) -> &[LifecycleEvent] {
        &self.events
    }

    /// Move to a new set of driving loops (`driving(i)` true for each active one). Loops that
    /// stop driving are cancelled before new ones are activated, so a trace reads in order.
    pub fn transition(&mut self, driving: impl Fn(usize) -> bool) -> &[LifecycleEvent] {
        self.events.clear();
        for (i, s) in self.status.iter_mut().enumerate() {
            if *s == LoopStatus::Active && !driving(i) {
                *s = LoopStatus::Inactive;
                self.events.push(LifecycleEvent {
                    loop_index: i,
                    kind: LifecycleKind::Cancelled,
                });
            }
        }
        for (i, s) in self.status.iter_mut().enumerate() {
            if *s == LoopStatus::Inactive && driving(i) {
                *s = LoopStatus::Active;
                self.events.push(LifecycleEvent {
                    loop_index: i,
                    kind: LifecycleKind::Activated,
                });
            }
        }
        &self.events
    }

    /// A driving loop ended its work (after the step's transition, so that the trace reads
    /// activated, then succeeded or failed). Ignored for a loop that does not drive; returns
    /// whether the ending took effect (the caller then calls the loop's hook).
    pub fn end(&mut self, loop_index: usize, ending: LoopEnding) -> bool {
        let Some(s) = self.status.get_mut(loop_index).filter(|s| **s == LoopStatus::Active) else {
            return false;
        };
        *s = LoopStatus::Inactive;
        self.events.push(LifecycleEvent {
            loop_index,
            kind: ending.kind(),
        });
        true
    }

    /// End of episode: every driving loop finishes.
    pub fn finish(&mut self) -> &[LifecycleEvent] {
        self.events.clear();
        for (i, s) in self.status.iter_mut().enumerate() {
            if *s == LoopStatus::Active {
                *s = LoopStatus::Inactive;
                self.events.push(LifecycleEvent {
                    loop_index: i,
                    kind: LifecycleKind::Finished,
                });
            }
        }
        &self.events
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn switching_cancels_then_activates() {
        let mut lc = Lifecycle::new(2);
        assert_eq!(
            lc.transition(|i| i == 0),
            &[LifecycleEvent {
                loop_index: 0,
                kind: LifecycleKind::Activated
            }]
        );
        assert!(lc.transition(|i| i == 0).is_empty());
        assert_eq!(
            lc.transition(|i| i == 1),
            &[
                LifecycleEvent {
                    loop_index: 0,
                    kind: LifecycleKind::Cancelled
                },
                LifecycleEvent {
                    loop_index: 1,
                    kind: LifecycleKind::Activated
                }
            ]
        );
        assert_eq!(
            lc.finish(),
            &[LifecycleEvent {
                loop_index: 1,
                kind: LifecycleKind::Finished
            }]
        );
        assert!(lc.status().iter().all(|s| *s == LoopStatus::Inactive));
    }

    #[test]
    fn a_driving_loop_ends_after_its_activation_and_a_resting_one_cannot() {
        let mut lc = Lifecycle::new(2);
        lc.transition(|i| i == 1);
        lc.end(0, LoopEnding::Failed);
        lc.end(1, LoopEnding::Succeeded);
        assert_eq!(
            lc.events(),
            &[
                LifecycleEvent {
                    loop_index: 1,
                    kind: LifecycleKind::Activated
                },
                LifecycleEvent {
                    loop_index: 1,
                    kind: LifecycleKind::Succeeded
                }
            ]
        );
        assert!(lc.status().iter().all(|s| *s == LoopStatus::Inactive));
        // Chosen again, it starts fresh.
        assert_eq!(lc.transition(|i| i == 1)[0].kind, LifecycleKind::Activated);
    }
}
