//! An echo bank's cells as one file: a process starts from the cells an earlier one built.
//!
//! The procedural bank costs seconds to build and is a pure function of its source, so a
//! snapshot of it is worth keeping between processes. A snapshot is outside input and is
//! checked, never trusted:
//! - its SHA-256 must match its content (a torn or damaged file);
//! - its key must be the caller's (what the cells were built from: source, classes, code);
//! - every cell must have the shape the bank's classes give it;
//! - every cell of a class must have the same number of repeats, and four cells of every
//!   class are built again and must equal the file's bit for bit: a last guard against a
//!   change the key cannot see.
//!
//! Only then does the bank take the cells; any failure leaves the bank as it was (lazy).
//!
//! Layout (little-endian): `BRKBANK1`, key length (u64) and key (UTF-8), cell count (u64),
//! then per cell in [`BankGrid::cells`] order rows, start, len (u64 each) and the left then
//! right samples (f32, rows × len each), and last the SHA-256 of everything before it.

use super::{BankError, CachedCell, EchoBank};
use crate::waveform::SAMPLES;
use sha2::{Digest, Sha256};
use std::io::Write;
use std::path::Path;
use std::sync::Arc;
use thiserror::Error;

const MAGIC: &[u8; 8] = b"BRKBANK1";

#[derive(Debug, Error)]
pub enum SnapshotError {
    #[error("{path}: {source}")]
    Io { path: String, source: std::io::Error },
    #[error("{path}: not a bank snapshot of this version, or damaged: {reason}")]
    Format { path: String, reason: String },
    #[error("{path}: stale: {reason}")]
    Stale { path: String, reason: String },
    #[error(transparent)]
    Bank(#[from] BankError),
}

/// Reads fields from the snapshot's bytes, each failure a [`SnapshotError::Format`].
struct Fields<'a> {
    bytes: &'a [u8],
    at: usize,
    path: &'a str,
}

impl<'a> Fields<'a> {
    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], SnapshotError> {
        let end = self
            .at
            .checked_add(n)
            .filter(|&e| e <= self.bytes.len())
            .ok_or_else(|| SnapshotError::Format {
                path: self.path.to_string(),
                reason: format!("ends inside {what}"),
            })?;
        let out = &self.bytes[self.at..end];
        self.at = end;
        Ok(out)
    }

    fn u64(&mut self, what: &str) -> Result<u64, SnapshotError> {
        let b = self.take(8, what)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(u64::from_le_bytes(a))
    }

    fn usize(&mut self, what: &str) -> Result<usize, SnapshotError> {
        let v = self.u64(what)?;
        usize::try_from(v).map_err(|_| self.format(format!("{what} {v} is too large")))
    }

    fn f32s(&mut self, n: usize, what: &str) -> Result<Vec<f32>, SnapshotError> {
        let bytes = n
            .checked_mul(4)
            .ok_or_else(|| self.format(format!("{what}: {n} samples")))?;
        let b = self.take(bytes, what)?;
        Ok(b.chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect())
    }

    fn format(&self, reason: String) -> SnapshotError {
        SnapshotError::Format {
            path: self.path.to_string(),
            reason,
        }
    }
}

impl EchoBank {
    /// Build every cell not built yet, and write them all to `path` with `key` (what they were
    /// built from). The file appears whole or not at all (written beside it, then renamed).
    pub fn save_snapshot(&self, path: &Path, key: &str) -> Result<(), SnapshotError> {
        let io = |source| SnapshotError::Io {
            path: path.display().to_string(),
            source,
        };
        // Where it cannot be written, say so before spending seconds building every cell.
        let tmp = path.with_extension(format!("tmp-{}", std::process::id()));
        let mut file = std::fs::File::create(&tmp).map_err(io)?;
        if let Err(e) = self.warm() {
            let _ = std::fs::remove_file(&tmp);
            return Err(e.into());
        }
        let cells = self.grid().cells(&self.classes);
        let mut out = Vec::with_capacity(self.cached_bytes() + 64 * cells.len() + key.len() + 64);
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&(key.len() as u64).to_le_bytes());
        out.extend_from_slice(key.as_bytes());
        out.extend_from_slice(&(cells.len() as u64).to_le_bytes());
        for &cell in &cells {
            let c = match self.cell(cell) {
                Ok(c) => c,
                Err(e) => {
                    let _ = std::fs::remove_file(&tmp);
                    return Err(e.into());
                }
            };
            for v in [c.rows, c.start, c.len] {
                out.extend_from_slice(&(v as u64).to_le_bytes());
            }
            for v in c.left.iter().chain(&c.right) {
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
        let digest = Sha256::digest(&out);
        out.extend_from_slice(&digest);
        let written = file.write_all(&out).and_then(|()| file.sync_all());
        drop(file);
        if let Err(e) = written.and_then(|()| std::fs::rename(&tmp, path)) {
            let _ = std::fs::remove_file(&tmp);
            return Err(io(e));
        }
        Ok(())
    }

    /// Take every cell from the snapshot at `path`, if it is whole, has `key`, fits this
    /// bank's classes and agrees with cells built again (see the module's list). On any
    /// error the bank is unchanged.
    pub fn load_snapshot(&self, path: &Path, key: &str) -> Result<(), SnapshotError> {
        let shown = path.display().to_string();
        let io = |source| SnapshotError::Io {
            path: shown.clone(),
            source,
        };
        // Every cell at its full length, both ears, a few dozen repeats: far above any bank.
        let cells = self.grid().cells(&self.classes);
        let most = 32 * 8 * SAMPLES as u64 * cells.len() as u64 + (1 << 20);
        let size = std::fs::metadata(path).map_err(io)?.len();
        if size > most {
            return Err(SnapshotError::Format {
                path: shown,
                reason: format!("{size} bytes, more than a bank of these classes can hold"),
            });
        }
        let bytes = std::fs::read(path).map_err(io)?;
        let format = |reason: &str| SnapshotError::Format {
            path: shown.clone(),
            reason: reason.to_string(),
        };
        let body_len = bytes
            .len()
            .checked_sub(32)
            .ok_or_else(|| format("shorter than its checksum"))?;
        let (body, digest) = bytes.split_at(body_len);
        if Sha256::digest(body).as_slice() != digest {
            return Err(format("its checksum does not match its content"));
        }
        let mut f = Fields {
            bytes: body,
            at: 0,
            path: &shown,
        };
        if f.take(MAGIC.len(), "the magic")? != MAGIC {
            return Err(format("no BRKBANK1 magic"));
        }
        let key_len = f.usize("the key length")?;
        let found = f.take(key_len, "the key")?;
        if found != key.as_bytes() {
            return Err(SnapshotError::Stale {
                path: shown,
                reason: "built from another source, class set or build".to_string(),
            });
        }
        if f.usize("the cell count")? != cells.len() {
            return Err(format("another number of cells than this bank has"));
        }
        let mut loaded = Vec::with_capacity(cells.len());
        for cell in &cells {
            let (rows, start, len) = (f.usize("rows")?, f.usize("start")?, f.usize("len")?);
            let class = self.classes.class(cell.class);
            let (s, e) = class.windows.span(cell.distance_m);
            let e = e.min(SAMPLES);
            if rows == 0 || start != s.min(e) || len != e - s.min(e) {
                return Err(format(&format!(
                    "cell {} has another shape than its class gives",
                    cell.describe(&self.classes)
                )));
            }
            let n = rows.checked_mul(len).ok_or_else(|| format("a cell too large"))?;
            let left = f.f32s(n, "left samples")?;
            let right = f.f32s(n, "right samples")?;
            loaded.push(CachedCell {
                rows,
                start,
                len,
                left,
                right,
            });
        }
        if f.at != body.len() {
            return Err(format("bytes after the last cell"));
        }
        // Cells of every class built again from the source and compared bit for bit: its
        // first and last, and two more the file's digest picks (another file, other cells).
        // Every cell of a class must have the repeats those have (synthesis draws among them).
        for (id, _) in self.classes.iter() {
            let of_class: Vec<usize> = (0..cells.len()).filter(|&i| cells[i].class == id).collect();
            let Some(&last) = of_class.last() else { continue };
            let pick = |b: usize| {
                let v = u16::from_le_bytes([digest[2 * b], digest[2 * b + 1]]) as usize;
                of_class[v % of_class.len()]
            };
            let mut rows = None;
            for i in [of_class[0], last, pick(id.index() % 8), pick((id.index() + 4) % 8)] {
                let fresh = self.build_cell(cells[i])?;
                if !same_bits(&fresh, &loaded[i]) {
                    return Err(SnapshotError::Stale {
                        path: shown,
                        reason: format!(
                            "cell {} differs from the one the source builds now",
                            cells[i].describe(&self.classes)
                        ),
                    });
                }
                rows = Some(fresh.rows);
            }
            if let Some(i) = of_class.iter().copied().find(|&i| Some(loaded[i].rows) != rows) {
                return Err(SnapshotError::Stale {
                    path: shown,
                    reason: format!(
                        "cell {} has another number of repeats",
                        cells[i].describe(&self.classes)
                    ),
                });
            }
        }
        for (cell, c) in cells.iter().zip(loaded) {
            if let Some(index) = self.grid().index(&self.classes, &self.offsets, *cell) {
                // A cell built meanwhile by another thread is the same (both are the source's).
                let _ = self.cells[index].set(Ok(Arc::new(c)));
            }
        }
        Ok(())
    }
}

/// Equal down to the sign of a zero and the payload of a NaN.
fn same_bits(a: &CachedCell, b: &CachedCell) -> bool {
    let bits = |c: &CachedCell| c.left.iter().chain(&c.right).map(|v| v.to_bits()).collect::<Vec<_>>();
    (a.rows, a.start, a.len) == (b.rows, b.start, b.len) && bits(a) == bits(b)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::classes::{reference, ClassRegistry};
    use crate::echo_bank::procedural::{ProceduralConfig, ProceduralSource};

    fn bank(seed: u64) -> EchoBank {
        let mut classes = ClassRegistry::new();
        classes.register(reference::pole()).unwrap();
        classes.register(reference::plant()).unwrap();
        let source = ProceduralSource::new(ProceduralConfig {
            seed,
            ..ProceduralConfig::default()
        });
        EchoBank::new(Arc::new(classes), Box::new(source))
    }

    fn all_cells(bank: &EchoBank) -> Vec<CachedCell> {
        bank.grid()
            .cells(bank.classes())
            .iter()
            .map(|c| bank.cell(*c).unwrap().clone())
            .collect()
    }

    #[test]
    fn a_snapshot_gives_back_every_cell_bit_for_bit_and_refuses_what_it_must() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bank.snapshot");
        let built = bank(1);
        built.save_snapshot(&path, "key 1").unwrap();
        let loaded = bank(1);
        loaded.load_snapshot(&path, "key 1").unwrap();
        assert_eq!(
            loaded.cached_bytes(),
            built.cached_bytes(),
            "every cell came from the file"
        );
        let (a, b) = (all_cells(&built), all_cells(&loaded));
        let bits = |cells: &[CachedCell]| -> Vec<u32> {
            cells
                .iter()
                .flat_map(|c| c.left.iter().chain(&c.right).map(|v| v.to_bits()))
                .collect()
        };
        assert_eq!(bits(&a), bits(&b));

        // Another key: stale, and the bank stays lazy.
        let other = bank(1);
        assert!(matches!(
            other.load_snapshot(&path, "key 2"),
            Err(SnapshotError::Stale { .. })
        ));
        assert_eq!(other.cached_bytes(), 0);
        // Cells another source builds: stale, though the key says otherwise.
        let reseeded = bank(2);
        let err = reseeded.load_snapshot(&path, "key 1").unwrap_err();
        assert!(matches!(err, SnapshotError::Stale { .. }), "{err}");
        assert_eq!(reseeded.cached_bytes(), 0);
        // One flipped byte, a cut file, another file: refused.
        let mut bytes = std::fs::read(&path).unwrap();
        let middle = bytes.len() / 2;
        bytes[middle] ^= 1;
        std::fs::write(&path, &bytes).unwrap();
        assert!(matches!(
            bank(1).load_snapshot(&path, "key 1"),
            Err(SnapshotError::Format { .. })
        ));
        std::fs::write(&path, &bytes[..100]).unwrap();
        assert!(matches!(
            bank(1).load_snapshot(&path, "key 1"),
            Err(SnapshotError::Format { .. })
        ));
        std::fs::write(&path, b"").unwrap();
        assert!(bank(1).load_snapshot(&path, "key 1").is_err());
        assert!(matches!(
            bank(1).load_snapshot(&dir.path().join("absent"), "key 1"),
            Err(SnapshotError::Io { .. })
        ));
    }
}
