//! The arena reader (`specs/arenas/*.toml`, or an experiment's inline `[arena]`) on arbitrary
//! text: an error naming the file and key, or an arena whose objects are laid out, never a
//! panic (shapes, counts, coordinates, classes, overlaps and food regions alike).
#![no_main]

use brooks_worlds::arena::ArenaSpec;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(spec) = ArenaSpec::parse(text, "fuzz.toml") else { return };
    let Ok(catalog) = brooks_bat::assembly::reference_catalog() else { return };
    if let Ok(arena) = spec.build(&catalog.classes, None, "fuzz.toml", "") {
        assert!(!arena.objects.is_empty());
        let mut rng = brooks::SeedTree::new(0).rng();
        let _ = arena.draw_food_candidate(&mut rng);
    }
});
