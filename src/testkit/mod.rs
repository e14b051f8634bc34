//! The test kit (feature `testkit`): proptest strategies for the framework's types and
//! contract checks that any user's `Behavior`, `Arbiter`, `Environment` or `BatchSensor` can be run
//! through, the way Gymnasium's `check_env` serves environment authors.
//!
//! Each check returns `Err(ContractViolation)` with the smallest failing case proptest
//! found, so a test reads `check_behavior(...).unwrap()`.

mod contracts;
mod strategies;

pub use contracts::{
    check_arbiter, check_batch, check_behavior, check_env, check_subsumption, ArbiterCase, ArbiterSequence,
    ContractConfig, ContractViolation,
};
pub use strategies::{arbiter_cases, arbiter_sequences, binaural_envelope, cue_frame, motor_command, pose};
