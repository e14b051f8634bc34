//! The measured bank: real recordings in the `../shared/echoes` format (one ear, object at
//! 0°, a few distances), extended over the §1.2 grid (docs/reference-model.md §11.1).
//!
//! - An object cell (class, r, az) takes the recording of that class at the nearest measured
//!   distance r_m, cuts the class's window of r_m (§1.4), moves it to r by the §1.4 rule
//!   (shift, two-way absorption, per-sample spreading) and applies the procedural bank's
//!   two-ear directivity at az. It is added to a background row.
//! - A background row is a real recording with its object window replaced by noise of the
//!   calibrated noise model: the real emission leak, room clutter and noise stay.
//!
//! Files are named `<class>-<distance>m.npy` (`pole-1m.npy`, `planter-0.5m.npy`), N × 7000
//! float64; rows are repeats. Every row of the files is a repeat of every cell.

use super::procedural::ProceduralConfig;
use super::{BankError, BankGrid, CellId, CellRecordings, EchoSource};
use crate::classes::{ClassId, ClassRegistry, ObjectClass};
use crate::npy::{self, Matrix};
use crate::synthesis::shift::{paste, Placement};
use crate::synthesis::windows::Window;
use crate::waveform::SAMPLES;
use brooks::SeedTree;
use std::path::{Path, PathBuf};

/// One measured file.
#[derive(Clone, Debug)]
struct Measured {
    class: ClassId,
    distance_m: f64,
    rows: Matrix,
    /// Where the object's echo lies in it (its class's windows at its distance).
    windows: Vec<Window>,
}

pub struct MeasuredSource {
    dir: PathBuf,
    files: Vec<Measured>,
    grid: BankGrid,
    /// Directivity and noise model (shared with the procedural bank).
    model: ProceduralConfig,
}

impl MeasuredSource {
    /// Read every `<class>-<distance>m.npy` of `dir` whose prefix names one of `classes`
    /// (its name, layout folder or an alias: `planter-0.5m.npy` is the plant). Needs at least
    /// one recording; a cell of a class with none is refused when it is asked for.
    pub fn open(dir: &Path, classes: &ClassRegistry) -> Result<Self, BankError> {
        let layout = |reason: &str| BankError::Layout {
            path: dir.to_path_buf(),
            reason: reason.to_string(),
        };
        let entries = std::fs::read_dir(dir).map_err(|e| layout(&format!("cannot read the folder: {e}")))?;
        let mut files = Vec::new();
        let mut names: Vec<PathBuf> = entries.filter_map(|e| e.ok()).map(|e| e.path()).collect();
        names.sort();
        for path in names {
            let Some((class, distance_m)) = parse_name(&path, classes) else {
                continue;
            };
            let rows = npy::read(&path).map_err(|problem| BankError::File {
                path: path.clone(),
                problem,
            })?;
            rows.require_shape(None, Some(SAMPLES))
                .and_then(|()| rows.require_finite())
                .map_err(|problem| BankError::File {
                    path: path.clone(),
                    problem,
                })?;
            let windows = classes.class(class).windows.echo_windows(distance_m);
            files.push(Measured {
                class,
                distance_m,
                rows,
                windows,
            });
        }
        if files.is_empty() {
            let known: Vec<&str> = classes.names().collect();
            return Err(layout(&format!(
                "no recording of {} (expected files like pole-1m.npy, planter-0.5m.npy)",
                known.join(" or ")
            )));
        }
        Ok(Self {
            dir: dir.to_path_buf(),
            files,
            grid: BankGrid::reference(),
            model: ProceduralConfig::default(),
        })
    }

    fn nearest(&self, class: ClassId, r: f64) -> Option<&Measured> {
        self.files
            .iter()
            .filter(|f| f.class == class)
            .min_by(|a, b| (a.distance_m - r).abs().total_cmp(&(b.distance_m - r).abs()))
    }

    /// The file used for backgrounds: the one whose object covers the fewest samples, and of
    /// those the furthest (the pole recorded furthest away: its windows are the shortest and
    /// latest, so the most of the recording is untouched).
    fn background_file(&self) -> Option<&Measured> {
        let covered = |f: &Measured| -> usize {
            f.windows
                .iter()
                .map(|w| {
                    let (s, e) = w.samples();
                    e.saturating_sub(s)
                })
                .sum()
        };
        self.files
            .iter()
            .min_by(|a, b| covered(a).cmp(&covered(b)).then(b.distance_m.total_cmp(&a.distance_m)))
    }

    fn background_row(&self, row: usize, left_ear: bool, azimuth_deg: i32) -> Vec<f64> {
        let Some(file) = self.background_file() else {
            return vec![0.0; SAMPLES];
        };
        let r = row % file.rows.rows.max(1);
        let mut out = file
            .rows
            .row(r)
            .map(<[f64]>::to_vec)
            .unwrap_or_else(|| vec![0.0; SAMPLES]);
        let mut rng = SeedTree::new(self.model.seed)
            .child("measured-background")
            .index(row as u64)
            .index(u64::from(left_ear))
            .index((azimuth_deg + 1000) as u64)
            .rng();
        let mut noise = vec![0.0; SAMPLES];
        self.model.noise.add_to(&mut rng, &mut noise);
        // Replace the object's echo by noise, with the span covering the whole pulse tail.
        for w in &file.windows {
            let (s, e) = w.samples();
            let e = (e + 300).min(SAMPLES);
            out[s..e].copy_from_slice(&noise[s..e]);
        }
        out
    }
}

/// `pole-1m.npy` → (pole, 1.0); `planter-0.5m.npy` → (plant, 0.5).
fn parse_name(path: &Path, classes: &ClassRegistry) -> Option<(ClassId, f64)> {
    let stem = path.file_name()?.to_str()?.strip_suffix(".npy")?;
    let (class, distance) = stem.split_once('-')?;
    let class = classes.id(class).filter(|c| *c != ClassId::BACKGROUND)?;
    let distance: f64 = distance.strip_suffix('m')?.parse().ok()?;
    (distance.is_finite() && distance > 0.0).then_some((class, distance))
}

impl EchoSource for MeasuredSource {
    fn describe(&self) -> String {
        format!("measured:{}", self.dir.display())
    }

    fn grid(&self) -> &BankGrid {
        &self.grid
    }

    fn recordings(&self, class: &ObjectClass, cell: CellId) -> Result<CellRecordings, BankError> {
        if !self.grid.azimuths_deg.contains(&cell.azimuth_deg) {
            return Err(BankError::OffGrid {
                cell: format!("{} at {} m, {}°", class.name, cell.distance_m, cell.azimuth_deg),
            });
        }
        let rows = self.background_file().map_or(1, |f| f.rows.rows).max(1);
        let source = if cell.class == crate::classes::ClassId::BACKGROUND {
            None
        } else {
            Some(self.nearest(cell.class, cell.distance_m).ok_or_else(|| {
                BankError::Source(format!("{} holds no {} recording", self.dir.display(), class.name))
            })?)
        };
        let build = |left_ear: bool| {
            let mut data = Vec::with_capacity(rows * SAMPLES);
            for row in 0..rows {
                let mut rec = self.background_row(row, left_ear, cell.azimuth_deg);
                if let Some(file) = source {
                    let gain = self.model.directivity.gain(cell.azimuth_deg as f64, left_ear);
                    let real = file.rows.row(row % file.rows.rows.max(1)).unwrap_or(&[]);
                    for w in &file.windows {
                        let (s, e) = w.samples();
                        let placement = Placement::shift(w.start_m, file.distance_m, cell.distance_m, gain);
                        // The moved window replaces what the background row had there.
                        // Clamped: a class's windows are a user's, and may be empty or reach
                        // past the recording.
                        let to = placement.to.min(SAMPLES);
                        let n = e.saturating_sub(s).min(SAMPLES - to);
                        rec[to..to + n].iter_mut().for_each(|v| *v = 0.0);
                        let end = e.min(real.len());
                        paste(&real[s.min(end)..end], placement, &mut rec);
                    }
                }
                data.extend_from_slice(&rec);
            }
            Matrix {
                rows,
                columns: SAMPLES,
                data,
            }
        };
        Ok(CellRecordings {
            left: build(true),
            right: build(false),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_names_give_class_and_distance() {
        let mut classes = ClassRegistry::new();
        let pole = classes.register(crate::classes::reference::pole()).unwrap();
        let plant = classes.register(crate::classes::reference::plant()).unwrap();
        let parse = |name: &str| parse_name(Path::new(name), &classes);
        assert_eq!(parse("a/pole-1m.npy"), Some((pole, 1.0)));
        assert_eq!(parse("planter-0.5m.npy"), Some((plant, 0.5)));
        assert_eq!(parse("plant-0.75m.npy"), Some((plant, 0.75)));
        assert_eq!(parse("README.md"), None);
        assert_eq!(parse("background-0m.npy"), None);
        assert_eq!(parse("flower-1m.npy"), None);
    }
}
