//! The echo-bank snapshot reader on arbitrary bytes: a snapshot in the cache folder is
//! outside input. The fuzzer's bytes are the snapshot's body and the target appends their
//! SHA-256, so that the parser behind the checksum is what gets explored. Loading must
//! return an error or fill the bank, never panic, and a bank it refused stays empty.
#![no_main]

use brooks_worlds::classes::ClassRegistry;
use brooks_worlds::echo_bank::procedural::{ProceduralConfig, ProceduralSource};
use brooks_worlds::echo_bank::{BankGrid, EchoBank};
use libfuzzer_sys::fuzz_target;
use sha2::{Digest, Sha256};
use std::sync::Arc;

fuzz_target!(|body: &[u8]| {
    // The background class alone on one azimuth: one cell, so the checks are quick.
    let source = ProceduralSource::with_grid(ProceduralConfig::default(), BankGrid { azimuths_deg: vec![0] });
    let bank = EchoBank::new(Arc::new(ClassRegistry::new()), Box::new(source));
    let mut file = body.to_vec();
    file.extend_from_slice(&Sha256::digest(body));
    let path = std::env::temp_dir().join(format!("brooks-fuzz-{}.bank", std::process::id()));
    if std::fs::write(&path, &file).is_err() {
        return;
    }
    if bank.load_snapshot(&path, "fuzz").is_err() {
        assert_eq!(bank.cached_bytes(), 0, "a refused snapshot left cells behind");
    }
    let _ = std::fs::remove_file(&path);
});
