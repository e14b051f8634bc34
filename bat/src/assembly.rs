//! The reference bat, assembled from the library crates by name: the cochlea as its sensor,
//! a cue extractor, loops and an arbiter from [`Bat`]'s registries (the paper's `echo` cues,
//! `avoid` and `approach` loops, and its arbiters, docs/reference-model.md §3–§4, §6), and
//! EchoVR as its world, with the reference model's classes and arenas. A user's crate
//! registers its own parts in the same registries and flies them with the same battery
//! runner.

use crate::labeller::ForagingLabeller;
use crate::policy::{Policy, PolicySource};
use crate::BatError;
use brooks::registry::Registry;
use brooks::spec::AgentSpec;
use brooks::{
    Agent, Arbiter, ArbiterInput, AssemblyError, Behavior, BinauralEnvelope, BoxedBehavior, CueExtractor, SelectionEnv,
};
use brooks_arbiters::{
    EchoRule, EchoRuleConfig, Fixed, Layer, Oracle, OracleConfig, Priority, RandomChoice, Registered,
};
use brooks_behaviors::{Approach, Avoid, EchoCueExtractor, EchoCues};
use brooks_worlds::arena::{ArenaRef, ArenaRegistry, ArenaSpec};
use brooks_worlds::classes::{reference, ClassRegistry};
use brooks_worlds::cochlea::Cochlea;
use brooks_worlds::echo_bank::EchoBank;
use brooks_worlds::echo_vr::{EchoVr, HookFactory};
use brooks_worlds::experiment::{Catalog, ExperimentSpec, World};
use brooks_worlds::outcome::{LabelRules, Sides};
use std::sync::Arc;

/// A loop of the bat.
pub type BatLoop = dyn Behavior<EchoCues> + Send;
/// The bat's cue extractor, boxed so that it can be chosen by name.
pub type BatCues = Box<dyn CueExtractor<BinauralEnvelope, Frame = EchoCues> + Send>;
/// An arbiter of the bat, boxed so that it can be chosen at run time.
pub type BatArbiter = Box<dyn Arbiter<BinauralEnvelope, EchoCues> + Send>;
/// The bat.
pub type BatAgent = Agent<Cochlea, BatCues, BatArbiter>;
/// The SEN's training environment: EchoVR stepped by loop choice.
pub type TrainingEnv = SelectionEnv<EchoVr, Cochlea, BatCues>;

/// What an arbiter's constructor may use besides its name's parameter.
#[derive(Clone, Debug, Default)]
pub struct ArbiterArgs {
    /// The policy of a learned arbiter.
    pub policy: Option<Arc<Policy>>,
}

/// The bat's loops by name.
pub type LoopRegistry = Registry<BatLoop, ()>;
/// The bat's cue extractors by name.
pub type CueRegistry = Registry<dyn CueExtractor<BinauralEnvelope, Frame = EchoCues> + Send, ()>;
/// The bat's arbiters by name (`brooks run --arbiter NAME`).
pub type ArbiterRegistry = Registry<dyn Arbiter<BinauralEnvelope, EchoCues> + Send, ArbiterArgs>;

/// A constructor of a built-in arbiter: the parameter after the name's colon, the arguments.
type MakeArbiter = fn(Option<&str>, &ArbiterArgs) -> Result<BatArbiter, String>;

/// The bat's loop that steers away from obstacles and the one that steers toward food: the
/// names the classic arbiters route by.
const AWAY: &str = "avoid";
const TOWARD: &str = "approach";

/// `specs/arenas/box.toml` and `donut.toml`, embedded so that the paper's experiments run
/// from anywhere.
pub const REFERENCE_ARENAS: [(&str, &str); 2] = [
    ("box", include_str!("../../specs/arenas/box.toml")),
    ("donut", include_str!("../../specs/arenas/donut.toml")),
];

/// How the foraging labeller tells `miss` from `wrong_way` when the experiment does not say
/// (`labels.sides`): by the paper's last recorded y in the paper's arenas, where it means
/// "out of the start tunnel"; by the target's distance in any other, where y means nothing.
fn sides_of(spec: &ExperimentSpec) -> Sides {
    match &spec.arena {
        ArenaRef::Named(name) if REFERENCE_ARENAS.iter().any(|(n, _)| n == name) => Sides::Y,
        _ => Sides::Target,
    }
}

/// The reference model's world parts: the pole and the plant, the box and the donut.
pub fn reference_catalog() -> Result<Catalog, BatError> {
    let mut classes = ClassRegistry::new();
    classes.register(reference::pole()).map_err(invalid)?;
    classes.register(reference::plant()).map_err(invalid)?;
    let mut arenas = ArenaRegistry::default();
    for (name, text) in REFERENCE_ARENAS {
        let spec = ArenaSpec::parse(text, &format!("specs/arenas/{name}.toml"))?;
        arenas.register(name, spec).map_err(invalid)?;
    }
    Ok(Catalog {
        classes: Arc::new(classes),
        arenas,
    })
}

fn invalid(e: impl std::fmt::Display) -> BatError {
    BatError::Invalid(e.to_string())
}

/// The bat's parts by name, and the world parts they fly in.
pub struct Bat {
    pub catalog: Catalog,
    pub loops: LoopRegistry,
    pub cues: CueRegistry,
    pub arbiters: ArbiterRegistry,
    /// What changes in the world while the bat flies (a moving prey), for every world this
    /// bat builds: batteries, training environments, replays. None for the reference bat.
    pub world_hook: Option<HookFactory>,
}

impl Bat {
    /// The reference bat: its classes and arenas, the `echo` cues, the `avoid` and `approach`
    /// loops, and the arbiters of [`arbiters`].
    pub fn reference() -> Result<Self, BatError> {
        let mut loops = LoopRegistry::new("loop");
        loops
            .register(
                "avoid",
                "slow down and turn away from the louder ear (§4.1)",
                |_, _| Ok(Box::new(Avoid)),
            )
            .map_err(invalid)?;
        loops
            .register(
                "approach",
                "turn toward the louder ear, slow below 1 m (§4.2)",
                |_, _| Ok(Box::new(Approach)),
            )
            .map_err(invalid)?;
        let mut cues = CueRegistry::new("cue extractor");
        cues.register("echo", "echo-onset distance and IID from the envelope (§3)", |_, _| {
            Ok(Box::new(EchoCueExtractor::default()))
        })
        .map_err(invalid)?;
        Ok(Self {
            catalog: reference_catalog()?,
            loops,
            cues,
            arbiters: arbiters(),
            world_hook: None,
        })
    }

    /// The loops of `agent`, in order.
    pub fn loops_of(&self, agent: &AgentSpec) -> Result<Vec<BoxedBehavior<EchoCues>>, AssemblyError> {
        agent
            .loops
            .iter()
            .map(|name| self.loops.make(name, &()).map_err(AssemblyError::from))
            .collect()
    }

    /// The bat flying `spec` with `arbiter`: the cue extractor and loops its `[agent]`
    /// names, at the experiment's step length ([`brooks::spec::RunSpec::dt_s`], the one the
    /// world moves the body by). An error names the spec and the key at fault.
    pub fn agent(&self, spec: &ExperimentSpec, arbiter: BatArbiter) -> Result<BatAgent, BatError> {
        self.assemble(spec, arbiter).map_err(|(key, source)| BatError::Agent {
            origin: spec.origin.clone(),
            key,
            source,
        })
    }

    /// [`Bat::agent`] with the framework's error, as the battery runner's factory wants it: a
    /// world or runner of one's own builds the bat's agents here.
    pub fn agent_for_battery(&self, spec: &ExperimentSpec, choice: &ArbiterChoice) -> Result<BatAgent, AssemblyError> {
        self.battery_agent(spec, choice.build(&self.arbiters)?)
    }

    /// The bat flying `spec` with `arbiter`, with the framework's error.
    pub fn battery_agent(&self, spec: &ExperimentSpec, arbiter: BatArbiter) -> Result<BatAgent, AssemblyError> {
        self.assemble(spec, arbiter).map_err(|(_, source)| source)
    }

    /// The assembly, with the spec key each error is about.
    fn assemble(&self, spec: &ExperimentSpec, arbiter: BatArbiter) -> Result<BatAgent, (&'static str, AssemblyError)> {
        let cues = self
            .cues
            .make(&spec.agent.cues, &())
            .map_err(|e| ("agent.cues", e.into()))?;
        let loops = self.loops_of(&spec.agent).map_err(|e| ("agent.loops", e))?;
        Agent::new(Cochlea::default(), cues, loops, arbiter, spec.run.dt_s()).map_err(|e| {
            let key = match e {
                AssemblyError::BadStep(_) | AssemblyError::Step { .. } => "run.call_rate_hz",
                _ => "agent.loops",
            };
            (key, e)
        })
    }

    /// The world of `spec`, its names resolved against the catalog.
    pub fn world_of(&self, spec: &ExperimentSpec) -> Result<World, BatError> {
        Ok(spec.world(&self.catalog)?)
    }

    /// EchoVR for `spec`, synthesising only the samples the bat's cochlea reads (its 50 bins
    /// cover 6250 of the 7000; every stage is causal, so the percept is the same).
    pub fn echo_vr(&self, spec: &ExperimentSpec, world: &World, bank: Arc<EchoBank>) -> EchoVr {
        let mut spec = spec.clone();
        spec.synthesis.samples = spec.synthesis.samples.min(Cochlea::default().samples_read());
        let world = EchoVr::new(&spec, world, bank);
        match &self.world_hook {
            Some(make) => world.with_hook(make()),
            None => world,
        }
    }

    /// The SEN's training environment for an experiment.
    pub fn training_env(&self, spec: &ExperimentSpec, bank: Arc<EchoBank>) -> Result<TrainingEnv, BatError> {
        let world = self.world_of(spec)?;
        let env = SelectionEnv::new(
            self.echo_vr(spec, &world, bank),
            Cochlea::default(),
            self.cues.make(&spec.agent.cues, &()).map_err(AssemblyError::from)?,
            self.loops_of(&spec.agent)?,
            spec.run.dt_s(),
        )?;
        env.with_end_on(spec.run.end_on.clone()).map_err(invalid)
    }

    /// The labeller of `spec`'s protocol (the reference protocols' `foraging`).
    pub fn labeller(&self, spec: &ExperimentSpec) -> Result<ForagingLabeller, BatError> {
        let protocol = &spec.protocol;
        match (protocol.labeller.as_str(), &protocol.labels) {
            ("foraging", Some(labels)) => Ok(ForagingLabeller::new(
                LabelRules {
                    sides: Some(labels.sides.unwrap_or_else(|| sides_of(spec))),
                    ..*labels
                },
                protocol.redraw_timeouts,
                protocol.successes_only,
            )),
            (other, _) => Err(BatError::Invalid(format!(
                "{}: the bat labels episodes with the `foraging` labeller; `{other}` is not one of its labellers",
                spec.origin
            ))),
        }
    }

    /// The loop names of `spec`'s agent, checked against the registry.
    pub fn loop_names(&self, spec: &ExperimentSpec) -> Result<Vec<String>, AssemblyError> {
        Ok(self
            .loops_of(&spec.agent)?
            .iter()
            .map(|l| l.name().into_owned())
            .collect())
    }
}

/// The echo-only rule arbiter with its default thresholds, between the bat's loops.
pub fn echo_rule() -> EchoRule {
    EchoRule::new(EchoRuleConfig::default(), AWAY, TOWARD)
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
                AWAY,
                move |i: &ArbiterInput<'_, BinauralEnvelope, EchoCues>| i.cues.onset_distance_m <= 0.5 && !food_like(i),
            ),
            Layer::new("food-like-echo", TOWARD, food_like),
        ],
        AWAY,
    )
}

/// The arbiters every bat knows: `sen` (the learned SEN of a policy), `rule` (echo only),
/// `oracle` (ground truth), `priority` (subsumption), `fixed:LOOP` and `random`.
pub fn arbiters() -> ArbiterRegistry {
    let mut r = ArbiterRegistry::new("arbiter");
    let entries: [(&str, &str, MakeArbiter); 6] = [
        (
            LEARNED,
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
            |_, _| Ok(Box::new(Oracle::new(OracleConfig::default(), AWAY, TOWARD))),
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

/// The arbiter that flies a policy file: the one place that knows it is `sen`.
const LEARNED: &str = "sen";

impl ArbiterChoice {
    /// Whether the arbiter called `name` flies a policy (`--policy` applies to it).
    pub fn takes_policy(name: &str) -> bool {
        name == LEARNED
    }

    /// `name` from `registry`. A policy selects the SEN (`name` must then be `sen` or absent);
    /// `sen` without a policy flies the committed default; no name and no policy is `rule`.
    pub fn new(
        registry: &ArbiterRegistry,
        name: Option<&str>,
        policy: Option<&PolicySource>,
    ) -> Result<Self, BatError> {
        let name = match (name, policy) {
            (None, Some(_)) => LEARNED,
            (Some(n), _) if Self::takes_policy(n) => LEARNED,
            (Some(other), Some(_)) => {
                return Err(BatError::Invalid(format!(
                    "a policy flies the SEN; it cannot be combined with arbiter `{other}`"
                )))
            }
            (Some(other), None) => other,
            (None, None) => "rule",
        };
        let policy = match policy {
            _ if !Self::takes_policy(name) => None,
            Some(source) => Some(Arc::new(Policy::load(source)?)),
            None => Some(Arc::new(Policy::default_policy()?)),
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
    /// It is named as chosen (`fixed:avoid`), whatever its type calls itself.
    pub fn build(&self, registry: &ArbiterRegistry) -> Result<BatArbiter, AssemblyError> {
        let arbiter = registry.make(&self.name, &self.args)?;
        Ok(Box::new(Registered::new(self.name.clone(), arbiter)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec() -> ExperimentSpec {
        crate::experiments::embedded("box-maze").unwrap()
    }

    #[test]
    fn miss_and_wrong_way_are_told_by_y_only_in_the_papers_arenas() {
        let bat = Bat::reference().unwrap();
        let sides = |spec: &ExperimentSpec| bat.labeller(spec).unwrap().rules().sides;
        assert_eq!(sides(&spec()), Some(Sides::Y));
        // The same walls under a name of one's own: y no longer means "out of the start tunnel".
        let mut own = spec();
        own.arena = ArenaRef::Inline(ArenaSpec::parse(REFERENCE_ARENAS[0].1, "own.toml").unwrap());
        assert_eq!(sides(&own), Some(Sides::Target));
        // An experiment that says which rule it wants gets it.
        if let Some(labels) = own.protocol.labels.as_mut() {
            labels.sides = Some(Sides::Y);
        }
        assert_eq!(sides(&own), Some(Sides::Y));
    }

    #[test]
    fn every_builtin_arbiter_drives_the_bat() {
        let bat = Bat::reference().unwrap();
        for name in [
            "sen",
            "rule",
            "oracle",
            "priority",
            "fixed:avoid",
            "fixed:approach",
            "random",
        ] {
            let choice = ArbiterChoice::new(&bat.arbiters, Some(name), None).unwrap();
            assert_eq!(choice.name(), name);
            assert!(
                bat.agent(&spec(), choice.build(&bat.arbiters).unwrap()).is_ok(),
                "{name}"
            );
        }
    }

    #[test]
    fn unknown_arbiters_loops_and_cues_are_refused_naming_what_exists() {
        let bat = Bat::reference().unwrap();
        let err = ArbiterChoice::new(&bat.arbiters, Some("sne"), None)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("unknown arbiter `sne`") && err.contains("fixed, oracle, priority, random, rule, sen"),
            "{err}"
        );
        let fixed = ArbiterChoice::new(&bat.arbiters, Some("fixed:dock"), None).unwrap();
        let err = bat
            .agent(&spec(), fixed.build(&bat.arbiters).unwrap())
            .err()
            .unwrap()
            .to_string();
        assert!(err.contains("no loop called `dock`"), "{err}");
        let err = ArbiterChoice::new(&bat.arbiters, Some("rule"), Some(&PolicySource::Default))
            .unwrap_err()
            .to_string();
        assert!(err.contains("a policy flies the SEN"), "{err}");
        let mut s = spec();
        s.agent.loops.push("dock".into());
        let err = bat.agent(&s, Box::new(RandomChoice)).err().unwrap().to_string();
        assert_eq!(
            err,
            "specs/experiments/box-maze.toml: key `agent.loops`: cannot assemble the agent: unknown loop `dock`; registered: approach, avoid"
        );
        s.agent.cues = "spectral".into();
        let err = bat.agent(&s, Box::new(RandomChoice)).err().unwrap().to_string();
        assert_eq!(
            err,
            "specs/experiments/box-maze.toml: key `agent.cues`: cannot assemble the agent: unknown cue extractor `spectral`; registered: echo"
        );
    }

    #[test]
    fn a_policy_for_other_loops_is_refused_naming_the_policy() {
        let bat = Bat::reference().unwrap();
        let sen = ArbiterChoice::new(&bat.arbiters, Some("sen"), None).unwrap();
        let mut s = spec();
        s.agent.loops.reverse();
        let err = bat
            .agent(&s, sen.build(&bat.arbiters).unwrap())
            .err()
            .unwrap()
            .to_string();
        assert!(
            err.contains("builtin:sen-default") && err.contains("[\"avoid\", \"approach\"]"),
            "{err}"
        );
    }

    #[test]
    fn the_reference_arenas_list_the_reference_code_objects() {
        let catalog = reference_catalog().unwrap();
        let world = spec().world(&catalog).unwrap();
        assert_eq!(world.arena.objects.len(), 228);
        let donut = crate::experiments::embedded("donut-maze")
            .unwrap()
            .world(&catalog)
            .unwrap();
        assert_eq!(donut.arena.objects.len(), 200);
    }
}
