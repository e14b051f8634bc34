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
//! classes (names, grids, radii, echo windows, their models' cache keys), the grid of
//! azimuths, this crate's version and the fingerprint of `brooks-worlds`' source. A class
//! whose model gives no cache key (the default for a user's model) keeps its banks off the
//! disk. The snapshot also builds a few cells of every class again and compares them bit for
//! bit, a last guard against a change no key saw (the core's seed tree, a dependency). Results
//! never depend on the cache: it holds exactly the cells the source builds (tested).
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

/// What the cells of a procedural bank are built from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BankKey {
    /// Names the bank within this process: classes whose models say no [cache key] are named
    /// by their model's address, so that only the very same model shares a bank.
    ///
    /// [cache key]: brooks_worlds::classes::ProceduralObject::cache_key
    pub in_process: String,
    /// Names it across processes and builds, when every class's model has a cache key.
    pub on_disk: Option<String>,
    /// The snapshot's file name: the bank's seed, settings and classes, not the build, so that
    /// a new build overwrites the snapshot of the old one instead of adding one.
    pub file: String,
}

/// The key of a procedural bank of `classes` on `grid`.
pub fn key(config: &ProceduralConfig, classes: &ClassRegistry, grid: &BankGrid) -> BankKey {
    let mut what = format!("{config:?}; azimuths {:?}", grid.azimuths_deg);
    let mut models = String::new();
    let mut cacheable = true;
    for (id, class) in classes.iter() {
        let spans: Vec<(usize, usize)> = class.distances_m.iter().map(|&d| class.windows.span(d)).collect();
        let model = class.model.cache_key();
        cacheable &= model.is_some();
        let _ = write!(
            what,
            "; class {} {} {:?} model {:?} contact {} body {} distances {:?} aspects {:?} spans {spans:?}",
            id.index(),
            class.name,
            class.folder,
            model,
            class.contact_radius_m,
            class.body_radius_m,
            class.distances_m,
            class.aspects_deg
        );
        if model.is_none() {
            // Its address: alive as long as a bank holding its registry is.
            let _ = write!(
                models,
                " {}:{:x}",
                id.index(),
                Arc::as_ptr(&class.model) as *const () as usize
            );
        }
    }
    let build = format!(
        "brooks-bat {}; brooks-worlds source {}",
        env!("CARGO_PKG_VERSION"),
        brooks_worlds::SOURCE_FINGERPRINT
    );
    let digest = Sha256::digest(what.as_bytes());
    let file = format!(
        "procedural-{}.bank",
        digest[..8].iter().map(|b| format!("{b:02x}")).collect::<String>()
    );
    let on_disk = cacheable.then(|| format!("{build}; {what}"));
    let in_process = match &on_disk {
        Some(k) => k.clone(),
        None => format!("{build}; {what}; models at{models}"),
    };
    BankKey {
        in_process,
        on_disk,
        file,
    }
}

/// One slot per bank key: the bank while it is alive. A slot's own lock is held while its bank
/// is built, so that threads wanting the same bank wait for one build and the others do not.
type Slot = Arc<Mutex<Weak<EchoBank>>>;

fn slots() -> &'static Mutex<HashMap<String, Slot>> {
    static SLOTS: std::sync::OnceLock<Mutex<HashMap<String, Slot>>> = std::sync::OnceLock::new();
    SLOTS.get_or_init(|| Mutex::new(HashMap::new()))
}

/// The bank of `key`: the one alive in this process, else `make()`'s, filled from the disk
/// cache (or, when there is none yet, built whole and written to it).
///
/// Call it outside rayon's pool when you can: a build runs on the pool, and a thread of the
/// pool that waits here for the same key's build would wait for itself.
pub fn shared(key: &BankKey, make: impl FnOnce() -> EchoBank) -> Arc<EchoBank> {
    shared_in(key, make, cache_dir())
}

/// [`shared`], with the disk cache in `dir` (none: in the process only).
fn shared_in(key: &BankKey, make: impl FnOnce() -> EchoBank, dir: Option<PathBuf>) -> Arc<EchoBank> {
    let slot = {
        let mut all = slots().lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        all.retain(|k, s| k == &key.in_process || Arc::strong_count(s) > 1 || alive(s));
        all.entry(key.in_process.clone()).or_default().clone()
    };
    let mut held = slot.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    if let Some(bank) = held.upgrade() {
        return bank;
    }
    let bank = Arc::new(make());
    if let (Some(dir), Some(disk_key)) = (dir, &key.on_disk) {
        from_disk(&bank, disk_key, &dir.join(&key.file));
    }
    *held = Arc::downgrade(&bank);
    bank
}

/// Whether a slot's bank is alive (a slot being built counts as alive).
fn alive(slot: &Slot) -> bool {
    slot.try_lock().map_or(true, |weak| weak.strong_count() > 0)
}

fn from_disk(bank: &EchoBank, key: &str, path: &std::path::Path) {
    match bank.load_snapshot(path, key) {
        Ok(()) => {
            tracing::info!("echo bank read from {}", path.display());
            return;
        }
        Err(SnapshotError::Io { source, .. }) if source.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => tracing::warn!("{e}; building the bank again"),
    }
    let saved = path
        .parent()
        .map_or(Ok(()), std::fs::create_dir_all)
        .map_err(|e| format!("{}: {e}", path.display()))
        .and_then(|()| bank.save_snapshot(path, key).map_err(|e| e.to_string()));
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
        let on_disk = base.on_disk.clone().expect("the reference classes are cacheable");
        assert!(on_disk.contains(brooks_worlds::SOURCE_FINGERPRINT));
        assert_eq!(base.in_process, on_disk);
        let narrow = BankGrid { azimuths_deg: vec![0] };
        for other in [
            key(&config(2), &classes(true), &grid),
            key(&config(1), &classes(false), &grid),
            key(&config(1), &classes(true), &narrow),
        ] {
            assert_ne!(other.on_disk, base.on_disk);
            assert_ne!(other.file, base.file);
        }
        assert_eq!(base, key(&config(1), &classes(true), &grid));
    }

    /// A user's model that says no cache key: no snapshot on disk, and a bank shared only
    /// with the very same model.
    #[test]
    fn a_model_without_a_cache_key_is_not_cached_on_disk() {
        use brooks_worlds::classes::ProceduralObject;
        use brooks_worlds::echo_bank::procedural::Scene;
        struct Silent;
        impl ProceduralObject for Silent {
            fn reflections(&self, _scene: &mut Scene<'_>) {}
        }
        let with_model = |model: Arc<dyn ProceduralObject>| {
            let mut c = classes(false);
            let mut bush = reference::plant();
            bush.name = "bush".into();
            bush.folder = "bush".into();
            bush.aliases.clear();
            bush.model = model;
            c.register(bush).unwrap();
            c
        };
        let model: Arc<dyn ProceduralObject> = Arc::new(Silent);
        let grid = BankGrid::reference();
        let a = key(&ProceduralConfig::default(), &with_model(model.clone()), &grid);
        let b = key(&ProceduralConfig::default(), &with_model(model), &grid);
        let c = key(&ProceduralConfig::default(), &with_model(Arc::new(Silent)), &grid);
        assert_eq!(a.on_disk, None);
        assert_eq!(a.in_process, b.in_process, "the same model shares its bank");
        assert_ne!(a.in_process, c.in_process, "another model of the same name does not");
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
        let key = BankKey {
            in_process: "test: a bank alive in the process is shared".into(),
            on_disk: None,
            file: String::new(),
        };
        let a = shared_in(&key, make, None);
        let b = shared_in(&key, make, None);
        assert!(Arc::ptr_eq(&a, &b));
        assert_eq!(made.load(std::sync::atomic::Ordering::SeqCst), 1);
        drop((a, b));
        let _c = shared_in(&key, make, None);
        assert_eq!(
            made.load(std::sync::atomic::Ordering::SeqCst),
            2,
            "a dropped bank is made again"
        );
    }
}
