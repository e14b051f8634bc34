//! Reading and writing 2-D float64 `.npy` files, the format of the measured echoes
//! (`../shared/echoes`) and of the authors' echo bank (rows = repeats, columns = samples).
//!
//! Written by hand rather than with a general numpy crate because Brooks needs exactly one
//! layout (little-endian float64, C order, one or two dimensions), strict validation with
//! errors that say what is wrong, and a reader that never panics on hostile input (the
//! `npy` fuzz target holds it to that). The format is numpy's NEP 1 (versions 1.0–3.0).

use std::io::Write;
use std::path::Path;
use thiserror::Error;

#[derive(Clone, Debug, Error, PartialEq)]
pub enum NpyError {
    #[error("not a numpy file (no \\x93NUMPY magic)")]
    NotNumpy,
    #[error("unsupported .npy version {0}.{1}")]
    Version(u8, u8),
    #[error("truncated: {0}")]
    Truncated(String),
    #[error("malformed header: {0}")]
    Header(String),
    #[error("dtype is {0}, expected little-endian float64 ('<f8')")]
    Dtype(String),
    #[error("Fortran-ordered arrays are not supported")]
    FortranOrder,
    #[error("shape {0:?}: expected one or two dimensions")]
    Dimensions(Vec<usize>),
    #[error("shape {got:?}, expected {expected}")]
    Shape { got: (usize, usize), expected: String },
    #[error("value at row {row}, column {column} is {value} (NaN and infinities are refused)")]
    NonFinite { row: usize, column: usize, value: f64 },
    #[error("{0}")]
    Io(String),
}

/// A row-major matrix of float64.
#[derive(Clone, Debug, PartialEq)]
pub struct Matrix {
    pub rows: usize,
    pub columns: usize,
    pub data: Vec<f64>,
}

impl Matrix {
    pub fn row(&self, i: usize) -> Option<&[f64]> {
        if i >= self.rows {
            return None;
        }
        self.data.get(i * self.columns..(i + 1) * self.columns)
    }

    /// Refuse NaN and infinities, naming the first one.
    pub fn require_finite(&self) -> Result<(), NpyError> {
        match self.data.iter().position(|v| !v.is_finite()) {
            None => Ok(()),
            Some(i) => Err(NpyError::NonFinite {
                row: i / self.columns.max(1),
                column: i % self.columns.max(1),
                value: self.data[i],
            }),
        }
    }

    /// Refuse a shape other than `rows × columns` (either may be `None` for "any").
    pub fn require_shape(&self, rows: Option<usize>, columns: Option<usize>) -> Result<(), NpyError> {
        let ok = rows.is_none_or(|r| r == self.rows) && columns.is_none_or(|c| c == self.columns);
        if ok && self.rows > 0 {
            return Ok(());
        }
        let show = |n: Option<usize>| n.map_or("N".to_string(), |n| n.to_string());
        Err(NpyError::Shape {
            got: (self.rows, self.columns),
            expected: format!("{} × {} with at least one row", show(rows), show(columns)),
        })
    }
}

/// Parse the bytes of a `.npy` file. A 1-D array reads as one row.
pub fn parse(bytes: &[u8]) -> Result<Matrix, NpyError> {
    if bytes.len() < 6 || &bytes[..6] != b"\x93NUMPY" {
        return Err(NpyError::NotNumpy);
    }
    let take = |range: std::ops::Range<usize>| {
        bytes
            .get(range.clone())
            .ok_or_else(|| NpyError::Truncated(format!("{} bytes, header needs {}", bytes.len(), range.end)))
    };
    let version = take(6..8)?;
    let (header_len, header_start) = match (version[0], version[1]) {
        (1, 0) => {
            let b = take(8..10)?;
            (u16::from_le_bytes([b[0], b[1]]) as usize, 10usize)
        }
        (2 | 3, 0) => {
            let b = take(8..12)?;
            (u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize, 12)
        }
        (major, minor) => return Err(NpyError::Version(major, minor)),
    };
    let header_end = header_start
        .checked_add(header_len)
        .ok_or_else(|| NpyError::Header("length overflows".into()))?;
    let header = take(header_start..header_end)?;
    let header = std::str::from_utf8(header).map_err(|_| NpyError::Header("not text".into()))?;
    let (descr, fortran, shape) = parse_header(header)?;
    if descr != "<f8" {
        return Err(NpyError::Dtype(descr));
    }
    if fortran {
        return Err(NpyError::FortranOrder);
    }
    let (rows, columns) = match shape.as_slice() {
        [n] => (1, *n),
        [r, c] => (*r, *c),
        _ => return Err(NpyError::Dimensions(shape)),
    };
    let count = rows
        .checked_mul(columns)
        .ok_or_else(|| NpyError::Header(format!("shape {shape:?} overflows")))?;
    let data_bytes = count
        .checked_mul(8)
        .ok_or_else(|| NpyError::Header(format!("shape {shape:?} overflows")))?;
    let body = &bytes[header_end..];
    if body.len() != data_bytes {
        return Err(NpyError::Truncated(format!(
            "shape {rows} × {columns} needs {data_bytes} bytes of data, the file has {}",
            body.len()
        )));
    }
    let data = body
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
        .collect();
    Ok(Matrix { rows, columns, data })
}

/// The three entries of the header dictionary, e.g.
/// `{'descr': '<f8', 'fortran_order': False, 'shape': (25, 7000), }`.
fn parse_header(header: &str) -> Result<(String, bool, Vec<usize>), NpyError> {
    let bad = |why: &str| NpyError::Header(format!("{why} in {:?}", header.chars().take(120).collect::<String>()));
    let inner = header
        .trim()
        .strip_prefix('{')
        .and_then(|h| h.trim_end().strip_suffix('}'))
        .ok_or_else(|| bad("no dictionary"))?;
    let value_of = |key: &str| -> Result<&str, NpyError> {
        let quoted = format!("'{key}'");
        let at = inner.find(&quoted).ok_or_else(|| bad(&format!("no key {quoted}")))?;
        let rest = inner[at + quoted.len()..]
            .trim_start()
            .strip_prefix(':')
            .ok_or_else(|| bad("no ':'"))?;
        Ok(rest.trim_start())
    };
    let descr_raw = value_of("descr")?;
    let descr = descr_raw
        .strip_prefix('\'')
        .and_then(|d| d.split_once('\''))
        .map(|(d, _)| d.to_string())
        .ok_or_else(|| bad("descr is not a string"))?;
    let fortran_raw = value_of("fortran_order")?;
    let fortran = if fortran_raw.starts_with("False") {
        false
    } else if fortran_raw.starts_with("True") {
        true
    } else {
        return Err(bad("fortran_order is not a boolean"));
    };
    let shape_raw = value_of("shape")?;
    let tuple = shape_raw
        .strip_prefix('(')
        .and_then(|s| s.split_once(')'))
        .map(|(t, _)| t)
        .ok_or_else(|| bad("shape is not a tuple"))?;
    let shape = tuple
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse::<usize>().map_err(|_| bad("shape entry is not a size")))
        .collect::<Result<Vec<_>, _>>()?;
    Ok((descr, fortran, shape))
}

/// Serialise a matrix as a version-1.0 `.npy` (a one-row matrix is written as 2-D too).
/// Only the first rows × columns values are written, so the file always parses back.
pub fn to_bytes(m: &Matrix) -> Vec<u8> {
    let mut header = format!(
        "{{'descr': '<f8', 'fortran_order': False, 'shape': ({}, {}), }}",
        m.rows, m.columns
    );
    // Pad so that magic + version + length + header is a multiple of 64, ending in '\n'.
    let unpadded = 10 + header.len() + 1;
    header.push_str(&" ".repeat((64 - unpadded % 64) % 64));
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + 8 * m.data.len());
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    let count = m.rows.saturating_mul(m.columns);
    for i in 0..count {
        out.extend_from_slice(&m.data.get(i).copied().unwrap_or(0.0).to_le_bytes());
    }
    out
}

/// Read a `.npy` file.
pub fn read(path: &Path) -> Result<Matrix, NpyError> {
    let bytes = std::fs::read(path).map_err(|e| NpyError::Io(format!("cannot read: {e}")))?;
    parse(&bytes)
}

/// Write a `.npy` file (write to a temporary name, then rename, so readers never see half a file).
pub fn write(path: &Path, m: &Matrix) -> Result<(), NpyError> {
    let tmp = path.with_extension("npy.tmp");
    let io = |e: std::io::Error| NpyError::Io(format!("cannot write: {e}"));
    let mut f = std::fs::File::create(&tmp).map_err(io)?;
    f.write_all(&to_bytes(m)).map_err(io)?;
    f.sync_all().map_err(io)?;
    std::fs::rename(&tmp, path).map_err(io)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Matrix {
        Matrix {
            rows: 2,
            columns: 3,
            data: vec![1.0, -2.5, 3.25, 0.0, 1e-300, -7.0],
        }
    }

    #[test]
    fn round_trip() {
        let m = sample();
        let bytes = to_bytes(&m);
        assert_eq!((bytes.len() - 6 * 8) % 64, 0, "the header is padded to 64 bytes");
        assert_eq!(parse(&bytes).unwrap(), m);
    }

    #[test]
    fn malformed_files_are_refused_with_reasons() {
        let good = to_bytes(&sample());
        assert_eq!(parse(b"PK\x03\x04 zip"), Err(NpyError::NotNumpy));
        assert!(matches!(parse(&good[..good.len() - 3]), Err(NpyError::Truncated(_))));
        assert!(matches!(parse(&good[..20]), Err(NpyError::Truncated(_))));
        let replace = |from: &[u8], to: &[u8]| {
            let mut b = good.clone();
            let at = b.windows(from.len()).position(|w| w == from).unwrap();
            b[at..at + to.len()].copy_from_slice(to);
            b
        };
        assert_eq!(parse(&replace(b"<f8", b"<f4")), Err(NpyError::Dtype("<f4".into())));
        assert_eq!(parse(&replace(b"False", b"True ")), Err(NpyError::FortranOrder));
        let mut v9 = good.clone();
        v9[6] = 9;
        assert_eq!(parse(&v9), Err(NpyError::Version(9, 0)));
    }

    #[test]
    fn shape_and_finiteness_checks_name_the_problem() {
        let mut m = sample();
        assert!(m.require_shape(None, Some(3)).is_ok());
        assert!(matches!(m.require_shape(None, Some(7000)), Err(NpyError::Shape { .. })));
        m.data[4] = f64::NAN;
        assert!(matches!(
            m.require_finite(),
            Err(NpyError::NonFinite { row: 1, column: 1, .. })
        ));
    }
}
