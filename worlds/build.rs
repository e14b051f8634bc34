//! A fingerprint of this crate's source, for caches of what the code computes (echo-bank
//! snapshots): any edit of a Rust file under `src/` gives another fingerprint, so that a cache
//! built by other code is never taken for this code's. FNV-1a over the sorted paths and
//! contents: a change detector, not a security measure, and it needs no dependency.

use std::path::{Path, PathBuf};

fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for entry in entries.flatten() {
        let path = entry.path();
        // Not through symbolic links (a loop would never end); only Rust files, so that an
        // editor's swap file does not change the fingerprint.
        let Ok(kind) = entry.file_type() else { continue };
        if kind.is_dir() {
            files(&path, out);
        } else if kind.is_file() && path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

fn main() {
    println!("cargo:rerun-if-changed=src");
    let mut paths = Vec::new();
    files(Path::new("src"), &mut paths);
    paths.sort();
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    let mut feed = |bytes: &[u8]| {
        for &b in bytes {
            hash ^= u64::from(b);
            hash = hash.wrapping_mul(0x0100_0000_01b3);
        }
    };
    for path in &paths {
        feed(path.to_string_lossy().as_bytes());
        feed(&std::fs::read(path).unwrap_or_default());
    }
    println!("cargo:rustc-env=BROOKS_WORLDS_SOURCE_FINGERPRINT={hash:016x}");
}
