//! The experiment-spec reader (`specs/experiments/*.toml`) on arbitrary text: an error or a
//! validated spec, never a panic; an accepted spec resolves its world against the reference
//! catalog (or is refused with an error) without panicking, and places its target.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(spec) = brooks_worlds::experiment::ExperimentSpec::parse(text, "fuzz.toml") else {
        return;
    };
    let Ok(catalog) = brooks_bat::assembly::reference_catalog() else { return };
    if let Ok(world) = spec.world(&catalog) {
        assert!(!world.arena.objects.is_empty());
        if let Some(target) = &world.task.target {
            let mut rng = brooks::SeedTree::new(0).rng();
            let _ = target.placement.position(&world.arena, 3, &mut rng);
        }
    }
});
