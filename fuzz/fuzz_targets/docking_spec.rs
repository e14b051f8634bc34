//! A docking experiment (`docking/specs/*.toml`) on arbitrary text: the experiment reader, then
//! the nectar bat's checks (its cues, its labeller and `[protocol.params]`) and the world with
//! the flower, each an error or a value, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;

fn nectar() -> Option<&'static brooks_docking::NectarBat> {
    static NECTAR: OnceLock<Option<brooks_docking::NectarBat>> = OnceLock::new();
    NECTAR.get_or_init(|| brooks_docking::NectarBat::new().ok()).as_ref()
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(spec) = brooks_bat::experiments::parse(text, "fuzz.toml") else {
        return;
    };
    let Some(nectar) = nectar() else { return };
    if let Ok(rules) = nectar.check(&spec) {
        assert!(rules.cone_deg > 0.0 && rules.cone_deg <= 180.0);
    }
    if let Ok(world) = nectar.world_of(&spec) {
        assert!(!world.arena.objects.is_empty() || world.task.target.is_some());
    }
});
