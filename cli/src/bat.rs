//! The reference bat, assembled: where its echoes come from, its agent (the cochlea, the echo
//! cues, the avoid and approach loops and an arbiter), its experiments and its training
//! environment. The one place that sees every crate, so the commands stay thin.

use brooks::{Agent, Arbiter, ArbiterInput, AssemblyError, BinauralEnvelope, BoxedBehavior, SelectionEnv};
use brooks_arbiters::sen::policy;
use brooks_arbiters::{EchoRule, EchoRuleConfig, Fixed, Layer, Oracle, Priority, RandomChoice, Sen};
use brooks_behaviors::{Approach, Avoid, EchoCueExtractor, EchoCues, CALL_RATE_HZ};
use brooks_worlds::cochlea::Cochlea;
use brooks_worlds::echo_bank::layout::LayoutSource;
use brooks_worlds::echo_bank::measured::MeasuredSource;
use brooks_worlds::echo_bank::procedural::{ProceduralConfig, ProceduralSource};
use brooks_worlds::echo_bank::{BankGrid, EchoBank, EchoSource};
use brooks_worlds::echo_vr::EchoVr;
use brooks_worlds::experiment::ExperimentSpec;
use brooks_worlds::synthesis::windows::span_of;
use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::sync::Arc;

/// Where recordings come from (REFERENCE_MODEL §11.1): `procedural`, `measured:DIR` or
/// `layout:DIR`.
#[derive(Clone, Debug, PartialEq)]
pub enum BankSpec {
    /// The embedded generator: any distance and integer azimuth, seeded.
    Procedural,
    /// The real one-ear recordings (`pole-1m.npy`, …) extended over the grid.
    Measured(PathBuf),
    /// A folder in the authors' layout.
    Layout(PathBuf),
}

impl FromStr for BankSpec {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let folder = |kind: &str, dir: &str| {
            if dir.is_empty() {
                Err(format!("bank '{s}': {kind}: needs a folder, e.g. {kind}:/data/bank"))
            } else {
                Ok(PathBuf::from(dir))
            }
        };
        match s.split_once(':') {
            None if s == "procedural" => Ok(BankSpec::Procedural),
            Some(("measured", dir)) => folder("measured", dir).map(BankSpec::Measured),
            Some(("layout", dir)) => folder("layout", dir).map(BankSpec::Layout),
            _ => Err(format!(
                "unknown bank '{s}': expected procedural, measured:DIR or layout:DIR"
            )),
        }
    }
}

impl fmt::Display for BankSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BankSpec::Procedural => f.write_str("procedural"),
            BankSpec::Measured(dir) => write!(f, "measured:{}", dir.display()),
            BankSpec::Layout(dir) => write!(f, "layout:{}", dir.display()),
        }
    }
}

impl BankSpec {
    /// The source; `procedural` is built from `config` (seed and repeats).
    pub fn source(&self, config: ProceduralConfig) -> Result<Box<dyn EchoSource>, String> {
        Ok(match self {
            BankSpec::Procedural => Box::new(ProceduralSource::new(config)),
            BankSpec::Measured(dir) => {
                Box::new(MeasuredSource::open(dir).map_err(|e| format!("cannot open {self}: {e}"))?)
            }
            BankSpec::Layout(dir) => Box::new(
                LayoutSource::open(dir, BankGrid::reference()).map_err(|e| format!("cannot open {self}: {e}"))?,
            ),
        })
    }

    /// The bank with its lazy cache, ready for synthesis.
    pub fn open(&self, seed: u64) -> Result<Arc<EchoBank>, String> {
        let source = self.source(ProceduralConfig {
            seed,
            ..ProceduralConfig::default()
        })?;
        Ok(Arc::new(EchoBank::new(source, span_of)))
    }
}

/// An arbiter of the bat, boxed so that a command can choose one at run time.
pub type BatArbiter = Box<dyn Arbiter<BinauralEnvelope, EchoCues> + Send>;
/// The bat.
pub type BatAgent = Agent<Cochlea, EchoCueExtractor, BatArbiter>;
/// The SEN's training environment: EchoVR stepped by loop choice.
pub type TrainingEnv = SelectionEnv<EchoVr, Cochlea, EchoCueExtractor>;

/// The bat's loops, in the order of the SEN's actions: 0 = avoid, 1 = approach (§6).
pub fn loops() -> Vec<BoxedBehavior<EchoCues>> {
    vec![Box::new(Avoid), Box::new(Approach)]
}

/// Seconds per call (50 Hz).
pub const DT_S: f64 = 1.0 / CALL_RATE_HZ;

/// The bat with an arbiter.
pub fn agent(arbiter: BatArbiter) -> Result<BatAgent, AssemblyError> {
    Agent::new(Cochlea::default(), EchoCueExtractor::default(), loops(), arbiter, DT_S)
}

/// The non-learned arbiters a command can name.
#[derive(Clone, Debug, PartialEq)]
pub enum ArbiterSpec {
    /// The echo-only rule: approach an isolated short packet, else avoid.
    Rule,
    /// Approach when the ground truth puts the food within hearing (privileged).
    Oracle,
    /// Subsumption: near obstacle → avoid, above food-like echo → approach, else avoid.
    Priority,
    /// Always this loop.
    Fixed(String),
    /// A uniformly random loop each step.
    Random,
}

impl FromStr for ArbiterSpec {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "rule" => Ok(Self::Rule),
            "oracle" => Ok(Self::Oracle),
            "priority" => Ok(Self::Priority),
            "random" => Ok(Self::Random),
            _ => match s.strip_prefix("fixed:") {
                Some(name @ ("avoid" | "approach")) => Ok(Self::Fixed(name.to_string())),
                _ => Err(format!(
                    "unknown arbiter '{s}': expected rule, oracle, priority, fixed:avoid, fixed:approach or random"
                )),
            },
        }
    }
}

impl fmt::Display for ArbiterSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Rule => f.write_str("rule"),
            Self::Oracle => f.write_str("oracle"),
            Self::Priority => f.write_str("priority"),
            Self::Fixed(name) => write!(f, "fixed:{name}"),
            Self::Random => f.write_str("random"),
        }
    }
}

impl ArbiterSpec {
    pub fn build(&self) -> BatArbiter {
        match self {
            Self::Rule => Box::new(echo_rule()),
            Self::Oracle => Box::new(Oracle::default()),
            Self::Priority => Box::new(subsumption()),
            Self::Fixed(name) => Box::new(Fixed::new(name.clone())),
            Self::Random => Box::new(RandomChoice),
        }
    }
}

/// An arbiter chosen on the command line: a non-learned one, or the SEN of a policy file.
#[derive(Clone, Debug)]
pub enum Choice {
    Rule(ArbiterSpec),
    Policy(Sen),
}

impl Choice {
    pub fn build(&self) -> BatArbiter {
        match self {
            Choice::Rule(spec) => spec.build(),
            Choice::Policy(sen) => Box::new(sen.clone()),
        }
    }
}

impl fmt::Display for Choice {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Choice::Rule(spec) => spec.fmt(f),
            Choice::Policy(_) => f.write_str("sen"),
        }
    }
}

/// The SEN of a policy file, checked against the bat's loops.
pub fn load_sen(path: &Path) -> Result<Sen, String> {
    let (weights, meta) = policy::load(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let sen = Sen::from_policy(weights, &meta);
    let names: Vec<std::borrow::Cow<'static, str>> = loops().iter().map(|l| l.name()).collect();
    <Sen as Arbiter<BinauralEnvelope, EchoCues>>::accepts(&sen, &names)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(sen)
}

fn echo_rule() -> EchoRule {
    // EchoCues has an `onset_bin` cue, so the rule always resolves.
    EchoRule::new::<EchoCues>(EchoRuleConfig::default()).unwrap_or_else(|| unreachable!("EchoCues has onset_bin"))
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

/// An experiment spec from a file, with synthesis trimmed to the samples the cochlea reads
/// (its 50 bins cover 6250 of the 7000; the filters are causal, so the percept is the same).
pub fn load_experiment(path: &Path) -> Result<ExperimentSpec, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    parse_experiment(&text, &path.display().to_string())
}

/// [`load_experiment`] from text.
pub fn parse_experiment(text: &str, origin: &str) -> Result<ExperimentSpec, String> {
    let mut spec = ExperimentSpec::parse(text, origin).map_err(|e| e.to_string())?;
    let cochlea = Cochlea::default();
    spec.synthesis.samples = spec
        .synthesis
        .samples
        .min(cochlea.config().bins * cochlea.config().block_samples);
    Ok(spec)
}

/// The experiments of the paper, embedded so that `brooks reproduce` runs from anywhere.
pub const EXPERIMENTS: [(&str, &str); 6] = [
    ("box-maze", include_str!("../../specs/experiments/box-maze.toml")),
    ("donut-maze", include_str!("../../specs/experiments/donut-maze.toml")),
    ("trap-box", include_str!("../../specs/experiments/trap-box.toml")),
    ("trap-donut", include_str!("../../specs/experiments/trap-donut.toml")),
    (
        "actuator-noise",
        include_str!("../../specs/experiments/actuator-noise.toml"),
    ),
    ("heat-map", include_str!("../../specs/experiments/heat-map.toml")),
];

/// The committed default policy: `models/sen-default.safetensors` in the working folder,
/// else the one of the source tree this binary was built from.
pub fn default_policy() -> PathBuf {
    let here = PathBuf::from("models/sen-default.safetensors");
    if here.is_file() {
        return here;
    }
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../models/sen-default.safetensors")
}

/// Everything a trace's episode header must say for `brooks replay` to rebuild the run.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunLabel {
    pub experiment: String,
    /// The experiment spec's TOML.
    pub spec: String,
    /// `sen` or a non-learned arbiter (`rule`, `fixed:avoid`, …).
    pub arbiter: String,
    #[serde(default)]
    pub policy: Option<String>,
    #[serde(default)]
    pub policy_hash: Option<String>,
    pub bank: String,
    pub bank_seed: u64,
}

impl RunLabel {
    pub fn to_label(&self) -> String {
        serde_json::to_string(self).unwrap_or_default()
    }
}

/// The content hash of a policy file, `None` when the file cannot be read or is not a valid
/// policy (the run that loads it reports why).
pub fn policy_hash(path: &Path) -> Option<String> {
    let bytes = std::fs::read(path).ok()?;
    brooks_arbiters::sen::policy::checked_hash(&bytes).ok()
}

/// The SEN's training environment for an experiment.
pub fn training_env(spec: &ExperimentSpec, bank: Arc<EchoBank>) -> Result<TrainingEnv, AssemblyError> {
    SelectionEnv::new(
        EchoVr::new(spec, bank),
        Cochlea::default(),
        EchoCueExtractor::default(),
        loops(),
        DT_S,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arbiter_specs_parse_and_print() {
        for s in ["rule", "oracle", "priority", "fixed:avoid", "fixed:approach", "random"] {
            assert_eq!(s.parse::<ArbiterSpec>().map(|a| a.to_string()), Ok(s.to_string()));
        }
        assert!("fixed:dock".parse::<ArbiterSpec>().is_err());
        assert!("sen".parse::<ArbiterSpec>().unwrap_err().contains("expected rule"));
    }

    #[test]
    fn every_arbiter_drives_the_bat() {
        for s in ["rule", "oracle", "priority", "fixed:avoid", "fixed:approach", "random"] {
            let spec: ArbiterSpec = s.parse().unwrap();
            assert!(agent(spec.build()).is_ok(), "{s}");
        }
    }

    #[test]
    fn bank_specs_parse() {
        assert_eq!("procedural".parse::<BankSpec>(), Ok(BankSpec::Procedural));
        assert_eq!(
            "measured:/data/echoes".parse::<BankSpec>(),
            Ok(BankSpec::Measured("/data/echoes".into()))
        );
        assert_eq!("layout:bank".parse::<BankSpec>(), Ok(BankSpec::Layout("bank".into())));
        // Only the first ':' separates: Windows drives and odd folder names survive.
        assert_eq!(
            "layout:C:\\bank".parse::<BankSpec>(),
            Ok(BankSpec::Layout("C:\\bank".into()))
        );
        for spec in ["procedural", "measured:/a/b", "layout:x"] {
            assert_eq!(spec.parse::<BankSpec>().map(|b| b.to_string()), Ok(spec.to_string()));
        }
    }

    #[test]
    fn bad_bank_specs_are_refused_with_the_expected_forms() {
        for bad in [
            "",
            "proc",
            "Procedural",
            "procedural:",
            "procedural:x",
            "measured",
            "layout",
            "disk:/x",
        ] {
            let err = bad.parse::<BankSpec>().unwrap_err();
            assert!(err.contains("procedural, measured:DIR or layout:DIR"), "{bad}: {err}");
        }
        for bad in ["measured:", "layout:"] {
            let err = bad.parse::<BankSpec>().unwrap_err();
            assert!(err.contains("needs a folder"), "{bad}: {err}");
        }
    }
}
