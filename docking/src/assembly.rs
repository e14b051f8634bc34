//! The nectar bat, assembled from Brooks' public parts the way `brooks-bat` assembles the
//! foraging one: its ear (cochlea and spectral stage), its cues, its loops (`avoid` and
//! `approach` of the foraging bat, `search` and `dock`) and its arbiters by name, EchoVR with the
//! flower registered beside the reference classes, and the framework's battery runner.

use crate::cues::{DockingCueExtractor, DockingCues, FlowerTemplates, FLOWER_LIKE};
use crate::dock::{Dock, DockConfig};
use crate::ear::{DockingEar, DockingPercept};
use crate::flower::{self, FlowerModel, FLOWER};
use crate::labeller::{DockingLabeller, DockingOutcome, DockingRules, LABELS};
use crate::search::Search;
use crate::DockingError;
use brooks::battery::{run_battery_batched, BatteryConfig, BatteryReport};
use brooks::registry::Registry;
use brooks::{Agent, Arbiter, ArbiterInput, AssemblyError, Behavior, BoxedBehavior, Features as _, Sensor as _};
use brooks_arbiters::{Disagreements, Fixed, Layer, Priority, RandomChoice, Registered, Shadowed, Utility};
use brooks_bat::{Policy, PolicySource};
use brooks_behaviors::{Approach, Avoid};
use brooks_sen::Sen;
use brooks_worlds::classes::ClassRegistry;
use brooks_worlds::echo_bank::EchoBank;
use brooks_worlds::echo_vr::{EchoVr, HookFactory};
use brooks_worlds::experiment::{Catalog, ExperimentSpec, World};
use std::sync::Arc;

/// The cue extractor a docking experiment names (`[agent] cues = "spectral"`).
pub const CUES: &str = "spectral";
/// The labeller a docking experiment names (`[protocol] labeller = "docking"`).
pub const LABELLER: &str = "docking";

/// A loop of the nectar bat.
pub type DockingLoop = dyn Behavior<DockingCues> + Send;
/// An arbiter of the nectar bat.
pub type DockingArbiter = Box<dyn Arbiter<DockingPercept, DockingCues> + Send>;
/// The nectar bat.
pub type DockingAgent = Agent<DockingEar, DockingCueExtractor, DockingArbiter>;
/// Its loops by name.
pub type LoopRegistry = Registry<DockingLoop, ()>;
/// Its arbiters by name; a learned one gets its network.
pub type ArbiterRegistry = Registry<dyn Arbiter<DockingPercept, DockingCues> + Send, Option<Arc<Sen>>>;

/// The committed three-loop SEN (`models/sen-docking.safetensors`, trained by
/// `brooks train docking/specs/dock-train.toml --seed 3`), embedded so that `sen` flies from anywhere.
pub const DEFAULT_POLICY_BYTES: &[u8] = include_bytes!("../../models/sen-docking.safetensors");
/// How the embedded policy is named in errors and tables.
pub const DEFAULT_POLICY: &str = "builtin:sen-docking";
/// A docking battery's results.
pub type DockingReport = BatteryReport<DockingOutcome>;

type Input<'a> = ArbiterInput<'a, DockingPercept, DockingCues>;

/// The names the arbiters route by.
const AVOID: &str = "avoid";
const SEARCH: &str = "search";
const DOCK: &str = "dock";

/// Whether the bat is docking: the echo is flower-like, or the flower heard last is within
/// 0.6 m (within 0.5 m the emission leak hides the flower's spectrum and its onset).
fn docking(i: &Input<'_>) -> bool {
    i.cues.flower_score >= FLOWER_LIKE || i.cues.flower_range_m <= 0.6
}

/// Brooks' subsumption for the nectar bat: avoid above dock above search. Avoid takes the body
/// for an echo within 1 m that is not the flower being docked at; dock for a flower-like echo (and
/// keeps it through the last half metre); else the bat searches.
pub fn subsumption() -> Priority<DockingPercept, DockingCues> {
    Priority::new(
        vec![
            Layer::new("obstacle-near", AVOID, |i: &Input<'_>| {
                i.cues.echo.onset_distance_m <= 1.0 && !docking(i)
            }),
            Layer::new("flower-echo", DOCK, docking),
        ],
        SEARCH,
    )
}

/// The flower score read as evidence: 0 at 0.85 and below (most foliage scores below), 1 at 1.
fn flower_evidence(i: &Input<'_>) -> f64 {
    ((i.cues.flower_score - 0.85) / 0.15).clamp(0.0, 1.0)
}

/// The utility arbiter for the nectar bat: graded scores, hysteresis 0.15.
/// - avoid: the nearer a non-flower echo (full at 0.8 m, none beyond 1.5 m), the more;
/// - dock: the more flower-like the echo (0 at a score of 0.85, 1 at 1), the more so the
///   nearer; it keeps 0.9 while the flower heard last is within 0.6 m (the last half metre);
/// - search: a constant 0.4, the default when nothing else is wanted.
pub fn utility() -> Result<Utility<DockingPercept, DockingCues>, String> {
    Ok(Utility::new(0.15)?
        .score(AVOID, |i: &Input<'_>| {
            let near = ((1.5 - i.cues.echo.onset_distance_m) / 0.7).clamp(0.0, 1.0);
            near * (1.0 - flower_evidence(i))
        })
        .score(DOCK, |i: &Input<'_>| {
            let near = ((3.0 - i.cues.echo.onset_distance_m) / 2.0).clamp(0.5, 1.0);
            let held = if i.cues.flower_range_m <= 0.6 { 0.9 } else { 0.0 };
            (flower_evidence(i) * near).max(held)
        })
        .score(SEARCH, |_: &Input<'_>| 0.4))
}

/// The arbiters every nectar bat knows.
pub fn arbiters() -> ArbiterRegistry {
    let mut r = ArbiterRegistry::new("arbiter");
    let _ = r.register(
        "sen",
        "the learned strategy-selection network (the committed one, or a policy file: --policy)",
        |_, sen: &Option<Arc<Sen>>| {
            let sen = sen.as_ref().ok_or("needs a policy")?;
            Ok(Box::new(Sen::clone(sen)))
        },
    );
    let _ = r.register("subsumption", "avoid above dock above search", |_, _| {
        Ok(Box::new(subsumption()))
    });
    let _ = r.register(
        "utility",
        "graded scores per loop, highest wins, hysteresis 0.15",
        |_, _| Ok(Box::new(utility()?)),
    );
    let _ = r.register("fixed", "always the loop after the colon", |param, _| {
        let name = param.ok_or("name the loop: fixed:LOOP")?;
        Ok(Box::new(Fixed::new(name.to_string())))
    });
    let _ = r.register("random", "a uniformly random loop each step", |_, _| {
        Ok(Box::new(RandomChoice))
    });
    r
}

/// The committed three-loop SEN.
pub fn default_sen() -> Result<Sen, DockingError> {
    let (weights, meta, _) = brooks_sen::policy::from_bytes_checked(DEFAULT_POLICY_BYTES)
        .map_err(|e| DockingError::Invalid(format!("{DEFAULT_POLICY}: {e}")))?;
    Ok(Sen::from_policy(weights, &meta).named(DEFAULT_POLICY))
}

/// The committed three-loop SEN's content hash.
pub fn default_policy_hash() -> Result<String, DockingError> {
    brooks_sen::policy::checked_hash(DEFAULT_POLICY_BYTES)
        .map_err(|e| DockingError::Invalid(format!("{DEFAULT_POLICY}: {e}")))
}

/// Register the flower in `classes` (with its default model).
pub fn register_classes(classes: &mut ClassRegistry) -> Result<(), DockingError> {
    let class = flower::flower(FlowerModel::default()).map_err(DockingError::Invalid)?;
    classes
        .register(class)
        .map_err(|e| DockingError::Invalid(e.to_string()))?;
    Ok(())
}

/// An arbiter chosen by name, with the network a learned one flies.
#[derive(Clone, Debug)]
pub struct ArbiterChoice {
    name: String,
    policy: Option<Arc<Sen>>,
    /// Where the policy came from, for errors.
    origin: String,
    /// The policy's verified content hash (`sha256:…`), for a learned arbiter.
    hash: Option<String>,
}

impl ArbiterChoice {
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Where the policy flown came from (`builtin:sen-docking` or a path), for a learned
    /// arbiter.
    pub fn policy_origin(&self) -> Option<&str> {
        self.policy.as_ref().map(|_| self.origin.as_str())
    }

    /// The flown policy's content hash, for a learned arbiter.
    pub fn policy_hash(&self) -> Option<&str> {
        self.hash.as_deref()
    }
}

/// The nectar bat's parts by name, and the world parts it flies in.
pub struct NectarBat {
    pub catalog: Catalog,
    pub loops: LoopRegistry,
    pub arbiters: ArbiterRegistry,
    /// What changes in the meadow while the bat flies (a flower that sways), for every world
    /// it builds; none by default.
    pub world_hook: Option<HookFactory>,
    templates: Arc<FlowerTemplates>,
}

impl NectarBat {
    /// The reference classes with the flower, the three loops and the arbiters of
    /// [`arbiters`]; the flower templates are learned once here.
    pub fn new() -> Result<Self, DockingError> {
        let mut catalog = brooks_bat::assembly::reference_catalog()?;
        let mut classes = catalog.classes.as_ref().clone();
        register_classes(&mut classes)?;
        catalog.classes = Arc::new(classes);
        let templates = FlowerTemplates::learn(&catalog.classes, &mut DockingEar::default().spectral)
            .map_err(DockingError::Invalid)?;
        let mut loops = LoopRegistry::new("loop");
        let invalid = |e: brooks::RegistryError| DockingError::Invalid(e.to_string());
        loops
            .register(AVOID, "the foraging bat's avoid loop (§4.1)", |_, _| {
                Ok(Box::new(Avoid))
            })
            .map_err(invalid)?;
        loops
            .register("approach", "the foraging bat's approach loop (§4.2)", |_, _| {
                Ok(Box::new(Approach))
            })
            .map_err(invalid)?;
        loops
            .register(
                SEARCH,
                "fly on, turn toward a flower-like echo, cast in circles without one",
                |_, _| Ok(Box::new(Search::default())),
            )
            .map_err(invalid)?;
        loops
            .register(DOCK, "home on the flower, slow down, hover in", |_, _| {
                Ok(Box::new(Dock::new(DockConfig::default())?))
            })
            .map_err(invalid)?;
        Ok(Self {
            catalog,
            loops,
            arbiters: arbiters(),
            world_hook: None,
            templates: Arc::new(templates),
        })
    }

    /// `name` from the registry; `sen` flies the policy file given, else the committed
    /// one ([`DEFAULT_POLICY`]). Built once, so that an unknown name
    /// fails before any run.
    pub fn choose(&self, name: &str, policy: Option<&PolicySource>) -> Result<ArbiterChoice, DockingError> {
        // The embedded policy, named as traces name it, is the default.
        let policy = policy.filter(|p| p.to_string() != DEFAULT_POLICY);
        let origin = policy.map_or(DEFAULT_POLICY.to_string(), ToString::to_string);
        let (policy, hash) = match (name, policy) {
            ("sen", Some(source)) => {
                let loaded = Policy::load(source)?;
                (Some(Arc::new(loaded.sen)), Some(loaded.hash))
            }
            ("sen", None) => (Some(Arc::new(default_sen()?)), Some(default_policy_hash()?)),
            _ => (None, None),
        };
        let choice = ArbiterChoice {
            name: name.to_string(),
            policy,
            origin,
            hash,
        };
        self.arbiters
            .make(&choice.name, &choice.policy)
            .map_err(AssemblyError::from)?;
        Ok(choice)
    }

    /// A fresh arbiter of `choice` (one per episode runner).
    pub fn arbiter_of(&self, choice: &ArbiterChoice) -> Result<DockingArbiter, DockingError> {
        Ok(self.make_arbiter(choice)?)
    }

    /// `choice`'s arbiter, named as chosen (`subsumption`, not its type's `priority`), as
    /// traces print it and `brooks replay` rebuilds it.
    fn make_arbiter(&self, choice: &ArbiterChoice) -> Result<DockingArbiter, AssemblyError> {
        let arbiter = self.arbiters.make(&choice.name, &choice.policy)?;
        Ok(Box::new(Registered::new(choice.name.clone(), arbiter)))
    }

    /// Check that `spec` is a docking experiment, naming the key at fault.
    pub fn check(&self, spec: &ExperimentSpec) -> Result<DockingRules, DockingError> {
        let fault = |key: &str, reason: String| DockingError::Key {
            origin: spec.origin.clone(),
            key: key.to_string(),
            reason,
        };
        if spec.agent.cues != CUES {
            return Err(fault(
                "agent.cues",
                format!("the nectar bat's cues are `{CUES}`, not `{}`", spec.agent.cues),
            ));
        }
        if spec.protocol.labeller != LABELLER {
            return Err(fault(
                "protocol.labeller",
                format!(
                    "the docking task's labeller is `{LABELLER}`, not `{}`",
                    spec.protocol.labeller
                ),
            ));
        }
        let p = &spec.protocol;
        if p.redraw_timeouts || p.successes_only {
            let key = if p.redraw_timeouts {
                "protocol.redraw_timeouts"
            } else {
                "protocol.successes_only"
            };
            return Err(fault(
                key,
                "the docking labeller keeps every episode; it does not re-draw".into(),
            ));
        }
        let labels: Vec<&str> = p.outcomes.iter().map(String::as_str).collect();
        if labels != LABELS {
            return Err(fault(
                "protocol.outcomes",
                format!("the docking task's outcomes are {LABELS:?}, in that order; got {labels:?}"),
            ));
        }
        DockingRules::from_params(&p.params).map_err(|(key, reason)| fault(&key, reason))
    }

    /// A network must read the ear's features: a policy of another width would be fed zeros
    /// (or cut short) without a word. Checked after the agent, so that a policy for other
    /// loops is refused first, by its loops.
    fn check_width(&self, spec: &ExperimentSpec, choice: &ArbiterChoice) -> Result<(), DockingError> {
        let Some(sen) = &choice.policy else {
            return Ok(());
        };
        self.agent(spec, Box::new(Sen::clone(sen)))?;
        let (inputs, features) = (sen.weights().architecture.inputs, self.blank_percept().feature_len());
        if inputs == features {
            return Ok(());
        }
        Err(DockingError::Key {
            origin: spec.origin.clone(),
            key: "agent.cues".into(),
            reason: format!(
                "the policy {} reads {inputs} features; the nectar bat's ear gives {features}",
                choice.origin
            ),
        })
    }

    /// The world of `spec`, its names resolved against the catalog (with the flower).
    pub fn world_of(&self, spec: &ExperimentSpec) -> Result<World, DockingError> {
        Ok(spec.world(&self.catalog)?)
    }

    /// The loops of `spec`'s agent, in order.
    pub fn loops_of(&self, spec: &ExperimentSpec) -> Result<Vec<BoxedBehavior<DockingCues>>, AssemblyError> {
        spec.agent
            .loops
            .iter()
            .map(|name| self.loops.make(name, &()).map_err(AssemblyError::from))
            .collect()
    }

    /// The nectar bat flying `spec` with `arbiter`.
    pub fn agent(&self, spec: &ExperimentSpec, arbiter: DockingArbiter) -> Result<DockingAgent, DockingError> {
        let loops = self.loops_of(spec).map_err(|source| DockingError::Agent {
            origin: spec.origin.clone(),
            key: "agent.loops",
            source,
        })?;
        let cues = self.cue_extractor();
        Agent::new(DockingEar::default(), cues, loops, arbiter, spec.run.dt_s()).map_err(|source| DockingError::Agent {
            origin: spec.origin.clone(),
            key: "agent.loops",
            source,
        })
    }

    /// A cue extractor with the templates learned once.
    pub fn cue_extractor(&self) -> DockingCueExtractor {
        DockingCueExtractor::new(self.templates.clone())
    }

    /// EchoVR for `spec`, synthesising only the samples the ear reads.
    pub fn echo_vr(&self, spec: &ExperimentSpec, world: &World, bank: Arc<EchoBank>) -> EchoVr {
        let mut spec = spec.clone();
        spec.synthesis.samples = spec.synthesis.samples.min(DockingEar::default().samples_read());
        let world = EchoVr::new(&spec, world, bank);
        match &self.world_hook {
            Some(make) => world.with_hook(make()),
            None => world,
        }
    }

    /// A battery config for `spec`, as the foraging bat's.
    pub fn battery_config(&self, spec: &ExperimentSpec, episodes: u64, seed: u64) -> BatteryConfig {
        let mut config = BatteryConfig::new(episodes, seed);
        config.name = spec.name.clone();
        config.rules = spec.run.rules();
        config.discards = spec.protocol.discards();
        config
    }

    /// Fly `spec` with `choice` for `config.episodes` episodes, labelled by the docking rules.
    pub fn battery(
        &self,
        spec: &ExperimentSpec,
        bank: Arc<EchoBank>,
        choice: &ArbiterChoice,
        config: &BatteryConfig,
    ) -> Result<DockingReport, DockingError> {
        Ok(self.battery_shadowed(spec, bank, choice, &[], config)?.0)
    }

    /// [`NectarBat::battery`], asking each of `shadows` on every step what it would have
    /// chosen: the report, and how often each chose otherwise (the episodes are the driver's
    /// alone).
    pub fn battery_shadowed(
        &self,
        spec: &ExperimentSpec,
        bank: Arc<EchoBank>,
        choice: &ArbiterChoice,
        shadows: &[ArbiterChoice],
        config: &BatteryConfig,
    ) -> Result<(DockingReport, Arc<Disagreements>), DockingError> {
        let rules = self.check(spec)?;
        let world = self.world_of(spec)?;
        for c in std::iter::once(choice).chain(shadows) {
            self.check_width(spec, c)?;
        }
        let counts = Disagreements::new(shadows.len());
        let make = |c: &ArbiterChoice| -> Result<DockingArbiter, AssemblyError> { self.make_arbiter(c) };
        let build = || -> Result<DockingArbiter, AssemblyError> {
            let others = shadows.iter().map(make).collect::<Result<Vec<_>, _>>()?;
            Ok(Shadowed::around(make(choice)?, others, &counts))
        };
        self.agent(spec, build()?)?;
        // Episodes side by side, `config.lanes` per thread, their echoes through the
        // cochlea together: the report of one at a time, sooner.
        Ok(run_battery_batched(
            || self.echo_vr(spec, &world, bank.clone()),
            || {
                self.agent(spec, build()?).map_err(|e| match e {
                    DockingError::Agent { source, .. } => source,
                    other => AssemblyError::Rejected {
                        arbiter: choice.name.clone(),
                        loops: spec.agent.loops.clone(),
                        reason: other.to_string(),
                    },
                })
            },
            || DockingLabeller::new(rules),
            config,
            &|_| {},
        )
        .map(|report| (report, counts.clone()))?)
    }

    /// The flower class's id in the catalog.
    pub fn flower_class(&self) -> Option<brooks_worlds::classes::ClassId> {
        self.catalog.classes.id(FLOWER)
    }

    /// A blank percept of the ear (for tests and tools).
    pub fn blank_percept(&self) -> DockingPercept {
        DockingEar::default().blank_percept()
    }
}
