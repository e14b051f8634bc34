//! The `.npy` reader on arbitrary bytes: it must return an error, never panic, and an accepted
//! matrix must serialise and parse back to the same matrix (bit for bit, so NaN counts).
#![no_main]

use brooks_worlds::npy::{parse, to_bytes, Matrix};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(m) = parse(data) {
        let again = parse(&to_bytes(&m));
        assert_eq!(again.as_ref().map(bits), Ok(bits(&m)));
    }
});

fn bits(m: &Matrix) -> (usize, usize, Vec<u64>) {
    (m.rows, m.columns, m.data.iter().map(|v| v.to_bits()).collect())
}
