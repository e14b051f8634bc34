//! Every reason the code gives resolves inside the tree: each section (`§5.8`) and open
//! question (`Q12`) of `docs/reference-model.md` that a source file, spec or document cites is
//! a heading there.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// The files that may cite the reference model: sources, specs, docs and scripts.
fn cited_files(root: &Path) -> Vec<PathBuf> {
    let mut out = vec![root.join("README.md")];
    let mut dirs: Vec<PathBuf> = [
        "src",
        "behaviors",
        "arbiters",
        "sen",
        "worlds",
        "bat",
        "cli",
        "specs",
        "tests",
        "docs",
        "examples",
        "fuzz/fuzz_targets",
        "python",
    ]
    .iter()
    .map(|d| root.join(d))
    .collect();
    while let Some(dir) = dirs.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else { continue };
        for entry in entries.flatten() {
            let path = entry.path();
            let name = path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            if path.is_dir() {
                if name != "target" && !name.starts_with('.') {
                    dirs.push(path);
                }
            } else if ["rs", "toml", "md", "py"]
                .iter()
                .any(|e| name.ends_with(&format!(".{e}")))
            {
                out.push(path);
            }
        }
    }
    out.sort();
    out
}

/// `§1.3`-style tokens (digits and dots after the section sign; `§II` is the paper's own).
fn sections(text: &str) -> Vec<String> {
    text.split('§')
        .skip(1)
        .filter_map(|rest| {
            let token: String = rest.chars().take_while(|c| c.is_ascii_digit() || *c == '.').collect();
            let token = token.trim_end_matches('.');
            (!token.is_empty()).then(|| format!("§{token}"))
        })
        .collect()
}

/// `Q12`-style tokens on lines that cite the reference model.
fn questions(text: &str) -> Vec<String> {
    text.lines()
        .filter(|l| l.contains("reference-model"))
        .flat_map(|l| {
            l.match_indices('Q').filter_map(move |(i, _)| {
                let digits: String = l[i + 1..].chars().take_while(char::is_ascii_digit).collect();
                let before = l[..i].chars().last();
                (!digits.is_empty() && !before.is_some_and(char::is_alphanumeric)).then(|| format!("Q{digits}"))
            })
        })
        .collect()
}

#[test]
fn every_cited_section_of_the_reference_model_exists() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let doc = std::fs::read_to_string(root.join("docs/reference-model.md")).unwrap();
    let headings: BTreeSet<String> = doc
        .lines()
        .filter(|l| l.starts_with('#'))
        .filter_map(|l| l.trim_start_matches('#').split_whitespace().next())
        .map(str::to_string)
        .collect();
    let mut missing = Vec::new();
    let mut cited = 0;
    for file in cited_files(root) {
        if file.ends_with("docs/reference-model.md") {
            continue;
        }
        let Ok(text) = std::fs::read_to_string(&file) else {
            continue;
        };
        for token in sections(&text).into_iter().chain(questions(&text)) {
            cited += 1;
            if !headings.contains(&token) {
                missing.push(format!(
                    "{}: {token}",
                    file.strip_prefix(root).unwrap_or(&file).display()
                ));
            }
        }
    }
    assert!(
        missing.is_empty(),
        "cited but not a heading of docs/reference-model.md: {missing:?}"
    );
    assert!(
        cited > 100,
        "only {cited} citations found: is the scan looking in the right place?"
    );
    // The glossary points into the same document.
    assert!(root.join("docs/glossary.md").is_file());
}

#[test]
fn the_citation_scanner_reads_sections_and_questions() {
    assert_eq!(sections("(§1.3–§1.5, paper §II; §2.)"), ["§1.3", "§1.5", "§2"]);
    assert_eq!(
        questions("docs/reference-model.md Q12, Q13; Q_approach"),
        ["Q12", "Q13"]
    );
    assert!(questions("Q12 without the document").is_empty());
}
