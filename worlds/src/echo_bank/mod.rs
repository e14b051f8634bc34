//! Echo banks: reference recordings on the grid of docs/reference-model.md §1.2, from one of three
//! interchangeable sources (§11.1), behind one interface.
//!
//! | source | what it is |
//! | --- | --- |
//! | [`procedural`] | the embedded default: a physically based generator calibrated on the real echoes |
//! | [`measured`] | the real recordings of `../shared/echoes` (one ear, 0°), extended over the grid |
//! | [`layout`] | a folder in the authors' layout `<class>/<DIST>_<AZ>/{left,right}.npy` |
//!
//! A source produces full recordings (rows × 7000 samples per ear, in the recordings'
//! units). [`EchoBank`] wraps a source with a lazy, thread-safe cache that keeps, per cell,
//! only the samples echo synthesis reads (the windows of §1.4), so that the default bank stays
//! in memory at a few tens of MB and costs nothing until a cell is first heard.

pub mod layout;
pub mod measured;
pub mod procedural;

use crate::npy::{Matrix, NpyError};
use crate::waveform::SAMPLES;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::PathBuf;
use std::sync::{Arc, OnceLock};
use thiserror::Error;

/// The three classes of the bank.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EchoClass {
    /// No object: the emission leak, room and noise.
    Background,
    /// The food: a cardboard pole, 10 cm in diameter.
    Pole,
    /// The obstacle: an artificial plant of about 50 cm.
    Plant,
}

impl EchoClass {
    pub const ALL: [EchoClass; 3] = [EchoClass::Background, EchoClass::Pole, EchoClass::Plant];

    /// Folder name in the authors' layout (`planter` in the paper's code).
    pub fn folder(self) -> &'static str {
        match self {
            EchoClass::Background => "background",
            EchoClass::Pole => "pole",
            EchoClass::Plant => "planter",
        }
    }

    pub fn parse(name: &str) -> Option<Self> {
        match name {
            "background" => Some(EchoClass::Background),
            "pole" => Some(EchoClass::Pole),
            "plant" | "planter" => Some(EchoClass::Plant),
            _ => None,
        }
    }
}

impl fmt::Display for EchoClass {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            EchoClass::Background => "background",
            EchoClass::Pole => "pole",
            EchoClass::Plant => "plant",
        })
    }
}

/// Which microphone.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Ear {
    Left,
    Right,
}

/// The grid of a bank: distances per class (m) and integer azimuths (°, + = left).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BankGrid {
    pub pole_distances_m: Vec<f64>,
    pub plant_distances_m: Vec<f64>,
    pub azimuths_deg: Vec<i32>,
}

impl BankGrid {
    /// The grid of docs/reference-model.md §1.2: pole 0.25–2.5 m, plant 0.5–2.5 m (0.25 m steps),
    /// background at 0 m, azimuths −45…45° in 1° steps.
    pub fn reference() -> Self {
        Self {
            pole_distances_m: (1..=10).map(|i| 0.25 * i as f64).collect(),
            plant_distances_m: (2..=10).map(|i| 0.25 * i as f64).collect(),
            azimuths_deg: (-45..=45).collect(),
        }
    }

    pub fn distances(&self, class: EchoClass) -> &[f64] {
        match class {
            EchoClass::Background => &[0.0],
            EchoClass::Pole => &self.pole_distances_m,
            EchoClass::Plant => &self.plant_distances_m,
        }
    }

    /// Every cell of the grid, background first.
    pub fn cells(&self) -> Vec<CellId> {
        let mut out = Vec::new();
        for class in EchoClass::ALL {
            for &distance_m in self.distances(class) {
                for &azimuth_deg in &self.azimuths_deg {
                    out.push(CellId {
                        class,
                        distance_m,
                        azimuth_deg,
                    });
                }
            }
        }
        out
    }

    fn index(&self, cell: CellId) -> Option<usize> {
        let az = self.azimuths_deg.iter().position(|a| *a == cell.azimuth_deg)?;
        let n_az = self.azimuths_deg.len();
        let d = self
            .distances(cell.class)
            .iter()
            .position(|d| (d - cell.distance_m).abs() < 1e-9)?;
        let offset = match cell.class {
            EchoClass::Background => 0,
            EchoClass::Pole => n_az,
            EchoClass::Plant => n_az * (1 + self.pole_distances_m.len()),
        };
        Some(offset + d * n_az + az)
    }

    fn len(&self) -> usize {
        self.azimuths_deg.len() * (1 + self.pole_distances_m.len() + self.plant_distances_m.len())
    }
}

/// One cell: a class at a reference distance and azimuth.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CellId {
    pub class: EchoClass,
    pub distance_m: f64,
    pub azimuth_deg: i32,
}

impl CellId {
    pub fn background(azimuth_deg: i32) -> Self {
        Self {
            class: EchoClass::Background,
            distance_m: 0.0,
            azimuth_deg,
        }
    }

    /// The folder of this cell in the authors' layout: `str(dist) + "_" + str(float(az))`,
    /// e.g. `pole/1.0_-3.0`, `background/0.0_0.0`.
    pub fn folder(&self) -> String {
        format!(
            "{}/{}_{}",
            self.class.folder(),
            python_float(self.distance_m),
            python_float(self.azimuth_deg as f64)
        )
    }
}

impl fmt::Display for CellId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} at {} m, {}°", self.class, self.distance_m, self.azimuth_deg)
    }
}

/// Python's `str(float)` for the values of the grid (`1.0`, `0.25`, `-3.0`).
pub fn python_float(v: f64) -> String {
    if v == v.trunc() && v.abs() < 1e15 {
        format!("{v:.1}")
    } else {
        format!("{v}")
    }
}

#[derive(Debug, Error, Clone, PartialEq)]
pub enum BankError {
    #[error("{path}: {problem}")]
    File { path: PathBuf, problem: NpyError },
    #[error("{path}: {reason}")]
    Layout { path: PathBuf, reason: String },
    #[error("cell {cell} is not on the bank's grid")]
    OffGrid { cell: String },
    #[error("{0}")]
    Source(String),
}

/// Both ears of a cell: each `rows × 7000`, the same number of rows.
#[derive(Clone, Debug, PartialEq)]
pub struct CellRecordings {
    pub left: Matrix,
    pub right: Matrix,
}

impl CellRecordings {
    pub fn ear(&self, ear: Ear) -> &Matrix {
        match ear {
            Ear::Left => &self.left,
            Ear::Right => &self.right,
        }
    }
}

/// Where recordings come from.
pub trait EchoSource: Send + Sync {
    /// One line for logs and traces (`procedural(seed 1)`, `layout:/data/bank`).
    fn describe(&self) -> String;
    fn grid(&self) -> &BankGrid;
    /// All repeats of both ears of one cell, as full recordings.
    fn recordings(&self, cell: CellId) -> Result<CellRecordings, BankError>;
}

/// The samples of one cell that synthesis reads: rows × [start, start + len) per ear, f32
/// (the recordings' precision is far below f32's 24 bits).
#[derive(Clone, Debug, PartialEq)]
pub struct CachedCell {
    pub rows: usize,
    pub start: usize,
    pub len: usize,
    left: Vec<f32>,
    right: Vec<f32>,
}

impl CachedCell {
    /// Keep samples [start, end) of every row; refuses recordings that are too short or
    /// have no rows (sources validate their files, this keeps the cache panic-free anyway).
    fn from_recordings(cell: CellId, rec: &CellRecordings, start: usize, end: usize) -> Result<Self, BankError> {
        let end = end.min(SAMPLES);
        let start = start.min(end);
        let len = end - start;
        let rows = rec.left.rows.min(rec.right.rows);
        let valid = |m: &Matrix| m.columns >= end && m.data.len() >= m.rows * m.columns;
        if rows == 0 || !valid(&rec.left) || !valid(&rec.right) {
            return Err(BankError::Source(format!(
                "cell {cell}: recordings with no rows or fewer than {end} samples"
            )));
        }
        let take = |m: &Matrix| -> Vec<f32> {
            (0..rows)
                .flat_map(|r| {
                    m.data[r * m.columns + start..r * m.columns + end]
                        .iter()
                        .map(|v| *v as f32)
                })
                .collect()
        };
        Ok(Self {
            rows,
            start,
            len,
            left: take(&rec.left),
            right: take(&rec.right),
        })
    }

    /// Samples [start, start + len) of repeat `row` (taken modulo the row count).
    pub fn row(&self, ear: Ear, row: usize) -> &[f32] {
        let r = row % self.rows.max(1);
        let data = match ear {
            Ear::Left => &self.left,
            Ear::Right => &self.right,
        };
        &data[r * self.len..(r + 1) * self.len]
    }

    pub fn bytes(&self) -> usize {
        4 * (self.left.len() + self.right.len())
    }
}

/// The sample span synthesis reads from a cell of `class` at `distance_m` (the union of
/// its windows, §1.4; the full recording for backgrounds).
pub type SpanOf = fn(EchoClass, f64) -> (usize, usize);

/// A source with a lazy per-cell cache. Shared between threads (`Arc<EchoBank>`); each cell
/// is built once, by whichever thread first needs it, and is a pure function of the source.
/// A cell that failed to load keeps its error for the bank's lifetime (open a new bank to
/// retry after fixing the files).
pub struct EchoBank {
    source: Box<dyn EchoSource>,
    span: SpanOf,
    cells: Vec<OnceLock<Result<Arc<CachedCell>, BankError>>>,
}

impl EchoBank {
    /// A bank for echo synthesis: each cell keeps the samples its class's windows read
    /// ([`crate::synthesis::windows::span_of`]).
    pub fn new(source: Box<dyn EchoSource>) -> Self {
        Self::with_span(source, crate::synthesis::windows::span_of)
    }

    /// A bank whose cells keep the samples `span` gives (for a reader other than the
    /// synthesiser).
    pub fn with_span(source: Box<dyn EchoSource>, span: SpanOf) -> Self {
        let n = source.grid().len();
        Self {
            source,
            span,
            cells: (0..n).map(|_| OnceLock::new()).collect(),
        }
    }

    pub fn source(&self) -> &dyn EchoSource {
        self.source.as_ref()
    }

    pub fn grid(&self) -> &BankGrid {
        self.source.grid()
    }

    pub fn describe(&self) -> String {
        self.source.describe()
    }

    /// The cached samples of a cell (built on first use).
    pub fn cell(&self, cell: CellId) -> Result<&CachedCell, BankError> {
        let index = self
            .grid()
            .index(cell)
            .ok_or_else(|| BankError::OffGrid { cell: cell.to_string() })?;
        let slot = self.cells[index].get_or_init(|| {
            let rec = self.source.recordings(cell)?;
            let (start, end) = (self.span)(cell.class, cell.distance_m);
            Ok(Arc::new(CachedCell::from_recordings(cell, &rec, start, end)?))
        });
        match slot {
            Ok(c) => Ok(c.as_ref()),
            Err(e) => Err(e.clone()),
        }
    }

    /// Build every cell now, on all cores (each is a pure function of the source, so the
    /// result is the same as building them lazily). A long run pays a few seconds up front
    /// instead of stalls the first time each cell is heard. Returns the first error.
    pub fn warm(&self) -> Result<(), BankError> {
        use rayon::prelude::*;
        self.grid()
            .cells()
            .par_iter()
            .try_for_each(|c| self.cell(*c).map(|_| ()))
    }

    /// Bytes held by the cells built so far.
    pub fn cached_bytes(&self) -> usize {
        self.cells
            .iter()
            .filter_map(|c| c.get())
            .filter_map(|r| r.as_ref().ok())
            .map(|c| c.bytes())
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn folder_names_follow_the_authors_layout() {
        assert_eq!(
            CellId {
                class: EchoClass::Pole,
                distance_m: 1.0,
                azimuth_deg: -3
            }
            .folder(),
            "pole/1.0_-3.0"
        );
        assert_eq!(
            CellId {
                class: EchoClass::Plant,
                distance_m: 0.75,
                azimuth_deg: 2
            }
            .folder(),
            "planter/0.75_2.0"
        );
        assert_eq!(CellId::background(0).folder(), "background/0.0_0.0");
        assert_eq!(
            CellId {
                class: EchoClass::Pole,
                distance_m: 1.5,
                azimuth_deg: 15
            }
            .folder(),
            "pole/1.5_15.0"
        );
    }

    #[test]
    fn the_reference_grid_has_the_papers_counts() {
        let g = BankGrid::reference();
        let cells = g.cells();
        assert_eq!(cells.len(), 91 + 910 + 819);
        for (i, c) in cells.iter().enumerate() {
            assert_eq!(g.index(*c), Some(i));
        }
    }
}
