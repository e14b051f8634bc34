//! `Sensor`: what the world hands over (a stimulus) → what the agent perceives.

/// A sensor turns a stimulus into a percept, writing into a percept the agent allocated once
/// (so the per-step path allocates nothing). A bat's cochlea is a sensor; so is a camera
/// model or a whisker array. Sensors may keep state between calls (filters, adaptation),
/// but must be deterministic: equal stimuli after equal resets give equal percepts.
pub trait Sensor {
    /// What the world delivers to this sensor each step (e.g. a binaural waveform).
    type Stimulus: ?Sized;
    /// What the sensor produces (e.g. a binaural envelope).
    type Percept;

    /// A percept of the right shape, filled with the sensor's "nothing heard" value.
    fn blank_percept(&self) -> Self::Percept;

    /// Process one stimulus. `percept` is the one the caller keeps from step to step (the
    /// previous percept, or a blank one): write all of it.
    fn sense(&mut self, stimulus: &Self::Stimulus, percept: &mut Self::Percept);

    /// Called at the start of every episode.
    fn reset(&mut self) {}
}
