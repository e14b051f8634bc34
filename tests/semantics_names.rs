//! Every rule of `specs/semantics.md` names a test; this checks that each named test exists.

use std::path::Path;

#[test]
fn every_test_named_in_the_semantics_exists() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let spec = std::fs::read_to_string(root.join("specs/semantics.md")).unwrap();
    let mut named = 0;
    for chunk in spec.split('`').skip(1).step_by(2) {
        let Some((file, test)) = chunk.split_once("::") else {
            continue;
        };
        if !file.starts_with("tests/") || !file.ends_with(".rs") {
            continue;
        }
        let source = std::fs::read_to_string(root.join(file))
            .unwrap_or_else(|_| panic!("{file} named in semantics.md does not exist"));
        let has_test = source
            .lines()
            .collect::<Vec<_>>()
            .windows(2)
            .any(|w| w[0].trim() == "#[test]" && w[1].trim_start().starts_with(&format!("fn {test}()")));
        assert!(
            has_test,
            "semantics.md names {file}::{test}, which is not a #[test] there"
        );
        named += 1;
    }
    // Rules 0–11 and 2b, 5b, 8b, two of them with two tests.
    assert!(named >= 17, "only {named} tests named");
}
