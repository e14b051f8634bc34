//! The experiment-spec reader (`specs/experiments/*.toml`) on arbitrary text: an error or a
//! validated spec, never a panic; an accepted spec builds its arena without panicking.
#![no_main]

use brooks_worlds::experiment::ExperimentSpec;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(spec) = ExperimentSpec::parse(text, "fuzz.toml") {
        let plants = spec.arena.plants();
        assert!(!plants.is_empty());
        let mut rng = brooks::SeedTree::new(0).rng();
        let _ = spec.task.placement.position(spec.arena, 3, &mut rng);
    }
});
