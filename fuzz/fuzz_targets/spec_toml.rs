//! The core's spec reader on arbitrary bytes: parsing and validation must return an error,
//! never panic, and an accepted spec must re-serialise and parse back to the same value.
#![no_main]

use brooks::spec::{parse, RunSpec};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(spec) = parse::<RunSpec>(text, "fuzz.toml") {
        let again = toml_roundtrip(&spec);
        assert_eq!(again.as_ref(), Some(&spec));
    }
});

fn toml_roundtrip(spec: &RunSpec) -> Option<RunSpec> {
    let text = brooks::spec::to_toml(spec).ok()?;
    parse::<RunSpec>(&text, "roundtrip.toml").ok()
}
