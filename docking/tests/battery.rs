//! The docking task through the public API: batteries are labelled with the task's outcomes
//! and reproducible, and bad input is refused naming the file, the key and the reason.

use brooks_bat::{BankSpec, PolicySource};
use brooks_docking::labeller::LABELS;
use brooks_docking::{experiments, NectarBat};
use brooks_worlds::echo_bank::EchoBank;
use std::sync::{Arc, OnceLock};

/// One nectar bat and one procedural bank (seed 1) for every test of this file, so that
/// the cells one test builds lazily serve the others.
fn shared() -> &'static (NectarBat, Arc<EchoBank>) {
    static SHARED: OnceLock<(NectarBat, Arc<EchoBank>)> = OnceLock::new();
    SHARED.get_or_init(|| {
        let nectar = NectarBat::new().unwrap();
        let bank = BankSpec::Procedural.open(&nectar.catalog.classes, 1).unwrap();
        (nectar, bank)
    })
}

fn fly(name: &str, arbiter: &str, episodes: u64) -> brooks_docking::assembly::DockingReport {
    let (nectar, bank) = shared();
    let bank = bank.clone();
    let spec = experiments::embedded(name).unwrap();
    let choice = nectar.choose(arbiter, None).unwrap();
    let config = nectar.battery_config(&spec, episodes, 3);
    nectar.battery(&spec, bank, &choice, &config).unwrap()
}

#[test]
fn meadow_batteries_dock_and_repeat_bit_for_bit() {
    let a = fly("meadow", "subsumption", 8);
    let b = fly("meadow", "subsumption", 8);
    assert_eq!(a.episodes.len(), 8);
    for (x, y) in a.episodes.iter().zip(&b.episodes) {
        assert_eq!(
            (x.steps, &x.selections, &x.outcome),
            (y.steps, &y.selections, &y.outcome)
        );
        assert!(LABELS.contains(&x.outcome.label.as_str()));
    }
    let docked: Vec<_> = a.episodes.iter().filter(|e| e.outcome.label == "docked").collect();
    assert!(
        !docked.is_empty(),
        "{:?}",
        a.episodes.iter().map(|e| &e.outcome.label).collect::<Vec<_>>()
    );
    for e in docked {
        // Docked: from inside the cone, at hover speed.
        assert!(e.outcome.contact_aspect_deg.is_some_and(|a| a.abs() <= 45.0));
        assert!(e.outcome.contact_speed_m_s.is_some_and(|v| v <= 0.301));
    }
}

#[test]
fn every_arena_flies_with_every_arbiter() {
    for name in ["meadow", "hedge", "two-flowers"] {
        for arbiter in ["utility", "subsumption", "fixed:dock", "random"] {
            let r = fly(name, arbiter, 2);
            assert_eq!(r.episodes.len(), 2, "{name} {arbiter}");
        }
    }
}

fn edited(replace: &str, with: &str) -> Result<(), String> {
    let nectar = NectarBat::new().map_err(|e| e.to_string())?;
    let text = experiments::EMBEDDED[0].1.replace(replace, with);
    assert_ne!(text, experiments::EMBEDDED[0].1, "the edit applies");
    let spec = brooks_bat::experiments::parse(&text, "meadow-edited.toml").map_err(|e| e.to_string())?;
    nectar.check(&spec).map_err(|e| e.to_string())?;
    nectar.world_of(&spec).map_err(|e| e.to_string())?;
    Ok(())
}

#[test]
fn bad_input_names_the_file_the_key_and_the_reason() {
    let err = edited("params = { cone_deg = 45.0", "params = { cone_deg = -5.0").unwrap_err();
    assert!(
        err.contains("meadow-edited.toml") && err.contains("protocol.params.cone_deg") && err.contains("(0, 180]"),
        "{err}"
    );
    let err = edited(", orientation_deg = -90.0", "").unwrap_err();
    assert!(
        err.contains("meadow-edited.toml") && err.contains("orientation_deg") && err.contains("flower"),
        "{err}"
    );
    let err = edited(
        "class = \"plant\"\nat = [-1.9, 1.4]",
        "class = \"lily\"\nat = [-1.9, 1.4]",
    )
    .unwrap_err();
    assert!(
        err.contains("meadow-edited.toml") && err.contains("unknown object class `lily`"),
        "{err}"
    );
    let err = edited("cues = \"spectral\"", "cues = \"echo\"").unwrap_err();
    assert!(err.contains("agent.cues"), "{err}");
}

/// One meadow episode under `sen` flying `policy` (the committed one for `None`).
fn meadow_under_sen(policy: Option<&PolicySource>) -> Result<usize, String> {
    let (nectar, bank) = shared();
    let spec = experiments::embedded("meadow").unwrap();
    let sen = nectar.choose("sen", policy).map_err(|e| e.to_string())?;
    let config = nectar.battery_config(&spec, 1, 1);
    let report = nectar.battery(&spec, bank.clone(), &sen, &config);
    report.map(|r| r.episodes.len()).map_err(|e| e.to_string())
}

#[test]
fn a_policy_for_two_loops_is_refused_by_a_three_loop_bat() {
    let err = meadow_under_sen(Some(&PolicySource::Default)).unwrap_err();
    assert!(
        err.contains("docking/specs/meadow.toml")
            && err.contains("agent.loops")
            && err.contains("[\"avoid\", \"approach\"]")
            && err.contains("\"dock\""),
        "{err}"
    );
    // Without a policy file, `sen` flies the committed three-loop network.
    assert_eq!(meadow_under_sen(None), Ok(1));
}

#[test]
fn a_policy_of_the_right_loops_but_another_width_is_refused() {
    use brooks_sen::network::Architecture;
    use brooks_sen::network::Weights;
    use brooks_sen::policy::{save, PolicyMeta};
    let architecture = Architecture {
        inputs: 100,
        hidden: vec![8],
        actions: 3,
        dueling: false,
    };
    let weights = Weights::initial(&architecture, brooks::SeedTree::new(1));
    let meta = PolicyMeta {
        architecture,
        actions: ["avoid", "search", "dock"].map(String::from).into(),
        observation: serde_json::json!({}),
        training_spec: String::new(),
        seed: 1,
        iterations: 0,
        notes: Default::default(),
    };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("narrow.safetensors");
    save(&path, &weights, &meta).unwrap();
    let err = meadow_under_sen(Some(&PolicySource::File(path))).unwrap_err();
    assert!(
        err.contains("docking/specs/meadow.toml")
            && err.contains("narrow.safetensors")
            && err.contains("reads 100 features"),
        "{err}"
    );
}
