//! The policy-file reader and the checkpoint's replay-buffer decoder on arbitrary bytes: an
//! error, never a panic; what is accepted round-trips.
#![no_main]

use brooks_sen::policy;
use brooks_sen::replay::Replay;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok((weights, meta)) = policy::from_bytes(data) {
        let bytes = policy::to_bytes(&weights, &meta).expect("an accepted policy re-encodes");
        assert!(policy::from_bytes(&bytes).is_ok());
    }
    if let Some(replay) = Replay::decode(data) {
        assert_eq!(Replay::decode(&replay.encode()).as_ref(), Some(&replay));
    }
});
