//! The reference bat, assembled from the library crates: the cochlea as its sensor, the echo
//! cues, the avoid and approach loops (docs/reference-model.md §3–§4), an arbiter chosen by
//! name, and EchoVR as its world. What a researcher imports to fly the paper's bat from code.

use crate::policy::{Policy, PolicySource};
use crate::BatError;
use brooks::registry::Registry;
use brooks::{Agent, Arbiter, ArbiterInput, AssemblyError, BinauralEnvelope, BoxedBehavior, SelectionEnv};
use brooks_arbiters::{EchoRule, EchoRuleConfig, Fixed, Layer, Oracle, Priority, RandomChoice};
use brooks_behaviors::{Approach, Avoid, EchoCueExtractor, EchoCues};
use brooks_worlds::cochlea::Cochlea;
use brooks_worlds::echo_bank::EchoBank;
use brooks_worlds::echo_vr::EchoVr;
use brooks_worlds::experiment::ExperimentSpec;
use std::borrow::Cow;
use std::sync::Arc;

/// An arbiter of the bat, boxed so that it can be chosen at run time.
pub type BatArbiter = Box<dyn Arbiter<BinauralEnvelope, EchoCues> + Send>;
/// The bat.
pub type BatAgent = Agent<Cochlea, EchoCueExtractor, BatArbiter>;
/// The SEN's training environment: EchoVR stepped by loop choice.
pub type TrainingEnv = SelectionEnv<EchoVr, Cochlea, EchoCueExtractor>;

/// What an arbiter's constructor may use besides its name's parameter.
#[derive(Clone, Debug, Default)]
pub struct ArbiterArgs {
    /// The policy of a learned arbiter.
    pub policy: Option<Arc<Policy>>,
}

/// A constructor of a built-in arbiter: the parameter after the name's colon, the arguments.
type MakeArbiter = fn(Option<&str>, &ArbiterArgs) -> Result<BatArbiter, String>;

/// The bat's arbiters by name (`brooks run --arbiter NAME`).
pub type ArbiterRegistry = Registry<dyn Arbiter<BinauralEnvelope, EchoCues> + Send, ArbiterArgs>;

/// The bat's loops, in the order of the SEN's actions: 0 = avoid, 1 = approach (§6).
pub fn loops() -> Vec<BoxedBehavior<EchoCues>> {
    vec![Box::new(Avoid), Box::new(Approach)]
}

/// The names of [`loops`], in order.
pub fn loop_names() -> Vec<Cow<'static, str>> {
    loops().iter().map(|l| l.name()).collect()
}

/// The bat flying `spec` with `arbiter`. Its step length is the experiment's
/// ([`brooks::spec::RunSpec::dt_s`]), the same the world moves the body by.
pub fn agent(spec: &ExperimentSpec, arbiter: BatArbiter) -> Result<BatAgent, AssemblyError> {
    Agent::new(
        Cochlea::default(),
        EchoCueExtractor::default(),
        loops(),
        arbiter,
        spec.run.dt_s(),
    )
}

/// EchoVR for `spec`, synthesising only the samples the bat's cochlea reads (its 50 bins
/// cover 6250 of the 7000; every stage is causal, so the percept is the same).
pub fn world(spec: &ExperimentSpec, bank: Arc<EchoBank>) -> EchoVr {
    let mut spec = spec.clone();
    spec.synthesis.samples = spec.synthesis.samples.min(Cochlea::default().samples_read());
    EchoVr::new(&spec, bank)
}

/// The SEN's training environment for an experiment.
pub fn training_env(spec: &ExperimentSpec, bank: Arc<EchoBank>) -> Result<TrainingEnv, AssemblyError> {
    SelectionEnv::new(
        world(spec, bank),
        Cochlea::default(),
        EchoCueExtractor::default(),
        loops(),
        spec.run.dt_s(),
    )
}

/// The echo-only rule arbiter with its default thresholds.
pub fn echo_rule() -> EchoRule {
    EchoRule::new(EchoRuleConfig::default())
}

/// Brooks' subsumption for the bat: the top layer avoids an obstacle closer than 0.5 m whose
/// echo is long (not the pole), the next approaches an isolated short packet, else avoid.
pub fn subsumption() -> Priority<BinauralEnvelope, EchoCues> {
    let config = EchoRuleConfig::default();
    let food_like = move |i: &ArbiterInput<'_, BinauralEnvelope, EchoCues>| {
        let onset = i.cues.onset_bin as usize;
        let n = EchoRule::packet_bins(i.percept, onset);
        onset < config.max_onset_bin && n > 0 && n <= config.max_packet_bins
    };
    Priority::new(
        vec![
            Layer::new(
                "obstacle-near",
                "avoid",
                move |i: &ArbiterInput<'_, BinauralEnvelope, EchoCues>| i.cues.onset_distance_m <= 0.5 && !food_like(i),
            ),
            Layer::new("food-like-echo", "approach", food_like),
        ],
        "avoid",
    )
}

/// The arbiters every bat knows: `sen` (the learned SEN of a policy), `rule` (echo only),
/// `oracle` (ground truth), `priority` (subsumption), `fixed:LOOP` and `random`.
pub fn arbiters() -> ArbiterRegistry {
    let mut r = ArbiterRegistry::new("arbiter");
    let entries: [(&str, &str, MakeArbiter); 6] = [
        (
            "sen",
            "the learned strategy-selection network of a policy file (--policy)",
            |_, args| {
                let policy = args.policy.as_ref().ok_or("needs a policy")?;
                Ok(Box::new(policy.sen.clone()))
            },
        ),
        (
            "rule",
            "echo only: approach an isolated short packet, else avoid",
            |_, _| Ok(Box::new(echo_rule())),
        ),
        (
            "oracle",
            "approach when the ground truth puts the food within hearing (privileged)",
            |_, _| Ok(Box::new(Oracle::default())),
        ),
        (
            "priority",
            "subsumption: near obstacle → avoid, food-like echo → approach, else avoid",
            |_, _| Ok(Box::new(subsumption())),
        ),
        (
            "fixed",
            "always the loop after the colon (fixed:avoid, fixed:approach)",
            |param, _| {
                let name = param.ok_or("name the loop: fixed:LOOP")?;
                Ok(Box::new(Fixed::new(name.to_string())))
            },
        ),
        ("random", "a uniformly random loop each step", |_, _| {
            Ok(Box::new(RandomChoice))
        }),
    ];
    for (name, description, make) in entries {
        // Built-in names are distinct and colon-free, so registering them cannot fail.
        let _ = r.register(name, description, make);
    }
    r
}

/// An arbiter chosen by name, with what it needs to be built once per worker: what
/// `brooks run --arbiter NAME [--policy FILE]` flies. The one place that knows that a
/// policy means the SEN.
#[derive(Clone, Debug)]
pub struct ArbiterChoice {
    name: String,
    args: ArbiterArgs,
}

impl ArbiterChoice {
    /// `name` from `registry`. A policy selects the SEN (`name` must then be `sen` or absent);
    /// `sen` without a policy flies the committed default.
    pub fn new(
        registry: &ArbiterRegistry,
        name: Option<&str>,
        policy: Option<&PolicySource>,
    ) -> Result<Self, BatError> {
        let name = match (name, policy) {
            (None | Some("sen"), Some(_)) | (Some("sen"), None) => "sen",
            (Some(other), Some(_)) => {
                return Err(BatError::Invalid(format!(
                    "a policy flies the SEN; it cannot be combined with arbiter `{other}`"
                )))
            }
            (Some(other), None) => other,
            (None, None) => "rule",
        };
        let policy = match (name, policy) {
            ("sen", Some(source)) => Some(Arc::new(Policy::load(source)?)),
            ("sen", None) => Some(Arc::new(Policy::default_policy()?)),
            _ => None,
        };
        let choice = Self {
            name: name.to_string(),
            args: ArbiterArgs { policy },
        };
        // Build once now, so that an unknown name or a bad parameter fails before any run.
        choice.build(registry)?;
        Ok(choice)
    }

    /// The arbiter's name as traces and tables print it (`sen`, `rule`, `fixed:avoid`).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The policy flown, for a learned arbiter.
    pub fn policy(&self) -> Option<&Policy> {
        self.args.policy.as_deref()
    }

    /// A fresh arbiter (one per worker of a battery).
    pub fn build(&self, registry: &ArbiterRegistry) -> Result<BatArbiter, AssemblyError> {
        Ok(registry.make(&self.name, &self.args)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec() -> ExperimentSpec {
        crate::experiments::embedded("box-maze").unwrap()
    }

    #[test]
    fn every_builtin_arbiter_drives_the_bat() {
        let registry = arbiters();
        for name in [
            "sen",
            "rule",
            "oracle",
            "priority",
            "fixed:avoid",
            "fixed:approach",
            "random",
        ] {
            let choice = ArbiterChoice::new(&registry, Some(name), None).unwrap();
            assert_eq!(choice.name(), name);
            assert!(agent(&spec(), choice.build(&registry).unwrap()).is_ok(), "{name}");
        }
    }

    #[test]
    fn unknown_arbiters_and_loops_are_refused_naming_what_exists() {
        let registry = arbiters();
        let err = ArbiterChoice::new(&registry, Some("sne"), None)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("unknown arbiter `sne`") && err.contains("fixed, oracle, priority, random, rule, sen"),
            "{err}"
        );
        let err = ArbiterChoice::new(&registry, Some("fixed:dock"), None)
            .map(|c| agent(&spec(), c.build(&registry).unwrap()))
            .unwrap()
            .err()
            .unwrap()
            .to_string();
        assert!(err.contains("no loop called `dock`"), "{err}");
        let err = ArbiterChoice::new(&registry, Some("rule"), Some(&PolicySource::Default))
            .unwrap_err()
            .to_string();
        assert!(err.contains("a policy flies the SEN"), "{err}");
    }
}
