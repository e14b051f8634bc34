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
pub mod snapshot;

use crate::classes::{ClassId, ClassRegistry, ObjectClass};
use crate::npy::{Matrix, NpyError};
use crate::waveform::SAMPLES;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use std::sync::{Arc, OnceLock};
use thiserror::Error;

/// Which microphone.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Ear {
    Left,
    Right,
}

/// The azimuths every class of a bank is recorded at (whole degrees, + = left): −45…45° in
/// 1° steps for the reference bank (§1.2). The distances and aspects are each class's own
/// ([`ObjectClass`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BankGrid {
    pub azimuths_deg: Vec<i32>,
}

impl BankGrid {
    /// The grid of docs/reference-model.md §1.2: azimuths −45…45° in 1° steps.
    pub fn reference() -> Self {
        Self {
            azimuths_deg: (-45..=45).collect(),
        }
    }

    /// Every cell of every class, background first, in the bank's order: class, distance,
    /// azimuth, aspect.
    pub fn cells(&self, classes: &ClassRegistry) -> Vec<CellId> {
        let mut out = Vec::new();
        for (id, class) in classes.iter() {
            for &distance_m in &class.distances_m {
                for &azimuth_deg in &self.azimuths_deg {
                    for &aspect_deg in &class.aspects_deg {
                        out.push(CellId {
                            class: id,
                            distance_m,
                            azimuth_deg,
                            aspect_deg,
                        });
                    }
                }
            }
        }
        out
    }

    /// The position of `cell` in [`BankGrid::cells`], given each class's first position.
    fn index(&self, classes: &ClassRegistry, offsets: &[usize], cell: CellId) -> Option<usize> {
        let class = classes.get(cell.class)?;
        let az = self.azimuths_deg.iter().position(|a| *a == cell.azimuth_deg)?;
        let d = class
            .distances_m
            .iter()
            .position(|d| (d - cell.distance_m).abs() < 1e-9)?;
        let aspect = class.aspects_deg.iter().position(|a| *a == cell.aspect_deg)?;
        let n_az = self.azimuths_deg.len();
        let n_aspect = class.aspects_deg.len();
        Some(offsets.get(cell.class.index())? + (d * n_az + az) * n_aspect + aspect)
    }

    /// Each class's first position in [`BankGrid::cells`], and the number of cells.
    fn offsets(&self, classes: &ClassRegistry) -> (Vec<usize>, usize) {
        let mut offsets = Vec::with_capacity(classes.len());
        let mut n = 0;
        for (_, class) in classes.iter() {
            offsets.push(n);
            n += class.distances_m.len() * self.azimuths_deg.len() * class.aspects_deg.len();
        }
        (offsets, n)
    }
}

/// One cell: a class at a recording distance, azimuth and aspect.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellId {
    pub class: ClassId,
    pub distance_m: f64,
    pub azimuth_deg: i32,
    /// The listener's bearing from the object's opening axis (0 for unoriented classes).
    pub aspect_deg: i32,
}

impl CellId {
    pub fn background(azimuth_deg: i32) -> Self {
        Self {
            class: ClassId::BACKGROUND,
            distance_m: 0.0,
            azimuth_deg,
            aspect_deg: 0,
        }
    }

    /// The folder of this cell in the authors' layout: `str(dist) + "_" + str(float(az))`,
    /// e.g. `pole/1.0_-3.0`, `background/0.0_0.0`; an oriented class adds `_` and the
    /// aspect (`flower/1.0_-3.0_90.0`).
    pub fn folder(&self, class: &ObjectClass) -> String {
        let mut f = format!(
            "{}/{}_{}",
            class.folder,
            python_float(self.distance_m),
            python_float(self.azimuth_deg as f64)
        );
        if class.is_oriented() {
            f.push('_');
            f.push_str(&python_float(self.aspect_deg as f64));
        }
        f
    }

    /// "pole at 1 m, 10°" (and the aspect for an oriented class), for messages.
    pub fn describe(&self, classes: &ClassRegistry) -> String {
        let class = classes.class(self.class);
        let mut s = format!("{} at {} m, {}°", class.name, self.distance_m, self.azimuth_deg);
        if class.is_oriented() {
            s.push_str(&format!(", aspect {}°", self.aspect_deg));
        }
        s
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
///
/// A source of clean clicks at the object's range, two repeats, louder in the ear the object is on:
///
/// ```
/// use brooks_worlds::classes::{reference, ClassRegistry, ObjectClass};
/// use brooks_worlds::echo_bank::{BankError, BankGrid, CellId, CellRecordings, Ear, EchoBank, EchoSource};
/// use brooks_worlds::npy::Matrix;
/// use brooks_worlds::waveform::{sample_at_range, SAMPLES};
/// use std::sync::Arc;
///
/// struct Clicks {
///     grid: BankGrid,
/// }
///
/// impl EchoSource for Clicks {
///     fn describe(&self) -> String {
///         "clicks".into()
///     }
///     fn grid(&self) -> &BankGrid {
///         &self.grid
///     }
///     fn recordings(&self, _class: &ObjectClass, cell: CellId) -> Result<CellRecordings, BankError> {
///         let ear = |gain: f64| {
///             let mut data = vec![0.0; 2 * SAMPLES]; // 2 repeats × 7000 samples
///             for row in 0..2 {
///                 data[row * SAMPLES + sample_at_range(cell.distance_m)] = gain;
///             }
///             Matrix { rows: 2, columns: SAMPLES, data }
///         };
///         let left = 1.0 + cell.azimuth_deg as f64 / 90.0; // azimuth > 0: on the left
///         Ok(CellRecordings { left: ear(left), right: ear(2.0 - left) })
///     }
/// }
///
/// # fn main() -> Result<(), Box<dyn std::error::Error>> {
/// let mut classes = ClassRegistry::new();
/// let pole = classes.register(reference::pole())?;
/// let source = Clicks { grid: BankGrid { azimuths_deg: vec![-30, 0, 30] } };
/// let bank = EchoBank::new(Arc::new(classes), Box::new(source));
/// let at = CellId { class: pole, distance_m: 1.0, azimuth_deg: 30, aspect_deg: 0 };
/// let cell = bank.cell(at)?; // cached: only the samples the pole's windows read
/// let peak = |ear| cell.row(ear, 1).iter().fold(0.0f32, |m, v| m.max(*v));
/// assert_eq!((peak(Ear::Left), peak(Ear::Right)), (4.0 / 3.0, 2.0 / 3.0));
/// assert!(bank.cell(CellId { azimuth_deg: 10, ..at }).is_err()); // not an azimuth of the grid
/// # Ok(())
/// # }
/// ```
pub trait EchoSource: Send + Sync {
    /// One line for logs and traces (`procedural(seed 1)`, `layout:/data/bank`).
    fn describe(&self) -> String;
    fn grid(&self) -> &BankGrid;
    /// All repeats of both ears of one cell of `class`, as full recordings.
    fn recordings(&self, class: &ObjectClass, cell: CellId) -> Result<CellRecordings, BankError>;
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
    fn from_recordings(cell: &str, rec: &CellRecordings, start: usize, end: usize) -> Result<Self, BankError> {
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

/// A source with a lazy per-cell cache. Shared between threads (`Arc<EchoBank>`); each cell
/// is built once, by whichever thread first needs it, and is a pure function of the source.
/// A cell keeps only the samples its class's synthesis rule reads
/// ([`EchoWindows::span`](crate::classes::EchoWindows::span)). A cell that failed to load
/// keeps its error for the bank's lifetime (open a new bank to retry after fixing the files).
pub struct EchoBank {
    classes: Arc<ClassRegistry>,
    source: Box<dyn EchoSource>,
    offsets: Vec<usize>,
    cells: Vec<OnceLock<Result<Arc<CachedCell>, BankError>>>,
}

impl EchoBank {
    /// A bank of `classes` from `source`.
    pub fn new(classes: Arc<ClassRegistry>, source: Box<dyn EchoSource>) -> Self {
        let (offsets, n) = source.grid().offsets(&classes);
        Self {
            classes,
            source,
            offsets,
            cells: (0..n).map(|_| OnceLock::new()).collect(),
        }
    }

    pub fn source(&self) -> &dyn EchoSource {
        self.source.as_ref()
    }

    pub fn grid(&self) -> &BankGrid {
        self.source.grid()
    }

    /// The classes the bank holds recordings of.
    pub fn classes(&self) -> &Arc<ClassRegistry> {
        &self.classes
    }

    pub fn describe(&self) -> String {
        self.source.describe()
    }

    /// The cached samples of a cell (built on first use).
    pub fn cell(&self, cell: CellId) -> Result<&CachedCell, BankError> {
        let index = self
            .grid()
            .index(&self.classes, &self.offsets, cell)
            .ok_or_else(|| BankError::OffGrid {
                cell: cell.describe(&self.classes),
            })?;
        let slot = self.cells[index].get_or_init(|| Ok(Arc::new(self.build_cell(cell)?)));
        match slot {
            Ok(c) => Ok(c.as_ref()),
            Err(e) => Err(e.clone()),
        }
    }

    /// A cell as the source gives it, kept to the samples its class's synthesis reads.
    fn build_cell(&self, cell: CellId) -> Result<CachedCell, BankError> {
        let class = self.classes.class(cell.class);
        let rec = self.source.recordings(class, cell)?;
        let (start, end) = class.windows.span(cell.distance_m);
        CachedCell::from_recordings(&cell.describe(&self.classes), &rec, start, end)
    }

    /// Build every cell now, on all cores (each is a pure function of the source, so the
    /// result is the same as building them lazily). A long run pays a few seconds up front
    /// instead of stalls the first time each cell is heard. Returns the first error.
    pub fn warm(&self) -> Result<(), BankError> {
        use rayon::prelude::*;
        self.grid()
            .cells(&self.classes)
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
    use crate::classes::reference;

    fn classes() -> ClassRegistry {
        let mut c = ClassRegistry::new();
        c.register(reference::pole()).unwrap();
        c.register(reference::plant()).unwrap();
        c
    }

    #[test]
    fn folder_names_follow_the_authors_layout() {
        let c = classes();
        let cell = |name: &str, distance_m: f64, azimuth_deg: i32| CellId {
            class: c.resolve(name).unwrap(),
            distance_m,
            azimuth_deg,
            aspect_deg: 0,
        };
        let folder = |cell: CellId| cell.folder(c.class(cell.class));
        assert_eq!(folder(cell("pole", 1.0, -3)), "pole/1.0_-3.0");
        assert_eq!(folder(cell("plant", 0.75, 2)), "planter/0.75_2.0");
        assert_eq!(folder(CellId::background(0)), "background/0.0_0.0");
        assert_eq!(folder(cell("pole", 1.5, 15)), "pole/1.5_15.0");
    }

    #[test]
    fn the_reference_grid_has_the_papers_counts() {
        let c = classes();
        let g = BankGrid::reference();
        let cells = g.cells(&c);
        assert_eq!(cells.len(), 91 + 910 + 819);
        let (offsets, n) = g.offsets(&c);
        assert_eq!(n, cells.len());
        for (i, cell) in cells.iter().enumerate() {
            assert_eq!(g.index(&c, &offsets, *cell), Some(i));
        }
    }
}
