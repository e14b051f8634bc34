//! The procedural bank, built once per machine and shared within a process.
//!
//! Building the procedural bank costs about five seconds, in every process that flies the bat
//! (`brooks run`, `train`, `reproduce`, tests). So:
//! - within a process, opening the same bank again returns the same [`EchoBank`] while one is
//!   alive;
//! - across processes, the first to need it builds every cell and writes a snapshot
//!   ([`brooks_worlds::echo_bank::snapshot`]) into the cache folder, and the next ones read it
//!   back (a fraction of a second), after the snapshot's own checks.
//!
//! The snapshot's key holds what the cells are built from: the generator's configuration, the
//! classes (names, grids, radii, echo windows), the grid of azimuths, this crate's version and
//! the fingerprint of `brooks-worlds`' source. The snapshot also builds two cells of every
//! class again and compares them, which covers a user's class whose model changed. Results
//! never depend on the cache: it holds exactly the cells the source builds (tested bit for
//! bit).
//!
//! The folder is `$BROOKS_CACHE_DIR`, else `$XDG_CACHE_HOME/brooks`, else `~/.cache/brooks`.
//! `BROOKS_BANK_CACHE=off` turns the disk cache off (the in-process sharing stays).

use brooks_worlds::classes::ClassRegistry;
use brooks_worlds::echo_bank::procedural::ProceduralConfig;
use brooks_worlds::echo_bank::snapshot::SnapshotError;
use brooks_worlds::echo_bank::{BankGrid, EchoBank};
use sha2::{Digest, Sha256};
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::sync::{Arc, Mutex, Weak};

/// The cache folder, or `None` when the disk cache is off or no folder can be named.
pub fn cache_dir() -> Option<PathBuf> {
    cache_dir_from(|name| std::env::var_os(name))
}

/// [`cache_dir`] from an environment given as a lookup (tests give their own).
fn cache_dir_from(env: impl Fn(&str) -> Option<std::ffi::OsString>) -> Option<PathBuf> {
    if env("BROOKS_BANK_CACHE").is_some_and(|v| v == "off") {
        return None;
    }
    let var = |name: &str| env(name).filter(|v| !v.is_empty()).map(PathBuf::from);
    var("BROOKS_CACHE_DIR")
        .or_else(|| var("XDG_CACHE_HOME").map(|d| d.join("brooks")))
        .or_else(|| var("HOME").map(|d| d.join(".cache").join("brooks")))
}

/// What the cells of a procedural bank of `classes` are built from, as one string.
pub fn key(config: &ProceduralConfig, classes: &ClassRegistry, grid: &BankGrid) -> String {
    let mut key = format!(
        "brooks-bat {}; brooks-worlds source {}; {config:?}; azimuths {:?}",
        env!("CARGO_PKG_VERSION"),
        brooks_worlds::SOURCE_FINGERPRINT,
        grid.azimuths_deg
    );
    for (id, class) in classes.iter() {
        let spans: Vec<(usize, usize)> = class.distances_m.iter().map(|&d| class.windows.span(d)).collect();
        let _ = write!(
            key,
            "; class {} {} {:?} contact {} body {} distances {:?} aspects {:?} spans {spans:?}",
            id.index(),
            class.name,
            class.folder,
            class.contact_radius_m,
            class.body_radius_m,
            class.distances_m,
            class.aspects_deg
        );
    }
    key
}

/// Banks alive in this process, by key.
fn alive() -> &'static Mutex<HashMap<String, Weak<EchoBank>>> {
    static ALIVE: std::sync::OnceLock<Mutex<HashMap<String, Weak<EchoBank>>>> = std::sync::OnceLock::new();
    ALIVE.get_or_init(|| Mutex::new(HashMap::new()))
}

/// The bank of `key`: the one alive in this process, else `make()`'s, filled from the disk
/// cache (or, when there is none yet, built whole and written to it).
pub fn shared(key: &str, make: impl FnOnce() -> EchoBank) -> Arc<EchoBank> {
    shared_in(key, make, cache_dir())
}

/// [`shared`], with the disk cache in `dir` (none: in the process only).
fn shared_in(key: &str, make: impl FnOnce() -> EchoBank, dir: Option<PathBuf>) -> Arc<EchoBank> {
    // Held while the bank is made, so that threads opening the same bank wait for one build.
    let mut banks = alive().lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    if let Some(bank) = banks.get(key).and_then(Weak::upgrade) {
        return bank;
    }
    banks.retain(|_, b| b.strong_count() > 0);
    let bank = Arc::new(make());
    if let Some(dir) = dir {
        from_disk(&bank, key, dir);
    }
    banks.insert(key.to_string(), Arc::downgrade(&bank));
    bank
}

fn from_disk(bank: &EchoBank, key: &str, dir: PathBuf) {
    let digest = Sha256::digest(key.as_bytes());
    let name: String = digest[..8].iter().map(|b| format!("{b:02x}")).collect();
    let path = dir.join(format!("procedural-{name}.bank"));
    match bank.load_snapshot(&path, key) {
        Ok(()) => {
            tracing::info!("echo bank read from {}", path.display());
            return;
        }
        Err(SnapshotError::Io { source, .. }) if source.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => tracing::warn!("{e}; building the bank again"),
    }
    let saved = std::fs::create_dir_all(&dir)
        .map_err(|e| format!("{}: {e}", dir.display()))
        .and_then(|()| bank.save_snapshot(&path, key).map_err(|e| e.to_string()));
    match saved {
        Ok(()) => tracing::info!("echo bank built and written to {}", path.display()),
        // The bank works without its snapshot: the next process builds it again.
        Err(e) => tracing::warn!("echo bank not cached: {e}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use brooks_worlds::classes::reference;
    use std::ffi::OsString;

    fn classes(with_plant: bool) -> ClassRegistry {
        let mut c = ClassRegistry::new();
        c.register(reference::pole()).unwrap();
        if with_plant {
            c.register(reference::plant()).unwrap();
        }
        c
    }

    #[test]
    fn the_key_changes_with_the_seed_the_classes_and_the_grid() {
        let config = |seed| ProceduralConfig {
            seed,
            ..ProceduralConfig::default()
        };
        let grid = BankGrid::reference();
        let base = key(&config(1), &classes(true), &grid);
        assert!(base.contains(brooks_worlds::SOURCE_FINGERPRINT));
        assert_ne!(base, key(&config(2), &classes(true), &grid));
        assert_ne!(base, key(&config(1), &classes(false), &grid));
        let narrow = BankGrid { azimuths_deg: vec![0] };
        assert_ne!(base, key(&config(1), &classes(true), &narrow));
        assert_eq!(base, key(&config(1), &classes(true), &grid));
    }

    #[test]
    fn the_cache_folder_follows_the_environment() {
        let env = |pairs: &'static [(&'static str, &'static str)]| {
            move |name: &str| pairs.iter().find(|(k, _)| *k == name).map(|(_, v)| OsString::from(v))
        };
        let dir = |pairs| cache_dir_from(env(pairs));
        assert_eq!(dir(&[("HOME", "/h")]), Some(PathBuf::from("/h/.cache/brooks")));
        assert_eq!(
            dir(&[("HOME", "/h"), ("XDG_CACHE_HOME", "/x")]),
            Some(PathBuf::from("/x/brooks"))
        );
        assert_eq!(
            dir(&[("XDG_CACHE_HOME", "/x"), ("BROOKS_CACHE_DIR", "/b")]),
            Some(PathBuf::from("/b"))
        );
        assert_eq!(dir(&[("BROOKS_CACHE_DIR", "/b"), ("BROOKS_BANK_CACHE", "off")]), None);
        assert_eq!(
            dir(&[("BROOKS_CACHE_DIR", ""), ("HOME", "/h")]),
            Some(PathBuf::from("/h/.cache/brooks"))
        );
        assert_eq!(dir(&[]), None);
    }

    #[test]
    fn a_bank_alive_in_the_process_is_shared() {
        let made = std::sync::atomic::AtomicUsize::new(0);
        let make = || {
            made.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
            let source = brooks_worlds::echo_bank::procedural::ProceduralSource::new(ProceduralConfig::default());
            EchoBank::new(Arc::new(classes(false)), Box::new(source))
        };
        // A key of its own, so that no other test's bank is found, and no disk cache.
        let key = "test: a bank alive in the process is shared";
        let a = shared_in(key, make, None);
        let b = shared_in(key, make, None);
        assert!(Arc::ptr_eq(&a, &b));
        assert_eq!(made.load(std::sync::atomic::Ordering::SeqCst), 1);
        drop((a, b));
        let _c = shared_in(key, make, None);
        assert_eq!(
            made.load(std::sync::atomic::Ordering::SeqCst),
            2,
            "a dropped bank is made again"
        );
    }
}
