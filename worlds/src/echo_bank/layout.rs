//! The reference-layout echo source: a bank stored the way the authors stored theirs
//! (docs/reference-model.md §1.2), `<class>/<DIST>_<AZ>/{left,right}.npy`, one float64 file per ear
//! with one row per repeat and 7000 samples per row.
//!
//! Opening checks only that every file of the grid is there, so that a bank with a hole fails
//! when it is chosen rather than minutes into a run. The files are read and checked when a cell
//! is first asked for: a full bank is gigabytes, and [`EchoBank`](super::EchoBank) caches what
//! it reads.

use super::{BankError, BankGrid, CellId, CellRecordings, EchoSource};
use crate::classes::{ClassRegistry, ObjectClass};
use crate::npy::{self, Matrix, NpyError};
use crate::waveform::SAMPLES;
use std::path::{Path, PathBuf};

const EARS: [&str; 2] = ["left.npy", "right.npy"];

/// A bank folder in the authors' layout.
pub struct LayoutSource {
    dir: PathBuf,
    grid: BankGrid,
    /// Each class's folder as found on disk (by class index): its layout folder, or its name
    /// or an alias where only that exists (`plant` in some copies of the data for `planter`).
    folders: Vec<String>,
}

impl LayoutSource {
    /// Open a bank of `classes` in `dir`, checking that every cell of the grid has its files.
    pub fn open(dir: &Path, classes: &ClassRegistry, grid: BankGrid) -> Result<Self, BankError> {
        require_dir(dir)?;
        let folders = classes
            .iter()
            .map(|(_, class)| {
                std::iter::once(&class.folder)
                    .chain(std::iter::once(&class.name))
                    .chain(&class.aliases)
                    .find(|f| dir.join(f).is_dir())
                    .unwrap_or(&class.folder)
                    .clone()
            })
            .collect();
        let source = Self {
            dir: dir.to_path_buf(),
            grid,
            folders,
        };
        for cell in source.grid.cells(classes) {
            let folder = source.cell_dir(classes.class(cell.class), cell);
            require_dir(&folder)?;
            for ear in EARS {
                let path = folder.join(ear);
                if !path.is_file() {
                    return Err(layout_error(&path, format!("missing {ear}")));
                }
            }
        }
        Ok(source)
    }

    /// [`CellId::folder`], with the class's folder replaced by the one on disk.
    fn cell_dir(&self, class: &ObjectClass, cell: CellId) -> PathBuf {
        let folder = cell.folder(class);
        let leaf = folder.rsplit('/').next().unwrap_or_default();
        let class_folder = self.folders.get(cell.class.index()).unwrap_or(&class.folder);
        self.dir.join(class_folder).join(leaf)
    }
}

impl EchoSource for LayoutSource {
    fn describe(&self) -> String {
        format!("layout:{}", self.dir.display())
    }

    fn grid(&self) -> &BankGrid {
        &self.grid
    }

    fn recordings(&self, class: &ObjectClass, cell: CellId) -> Result<CellRecordings, BankError> {
        // The grid accepts a distance within 1e-9 of its own, but the folder is spelled from
        // the class's value: 0.5 + 1e-12 must still read `0.5_…`.
        let distance_m = class
            .distances_m
            .iter()
            .copied()
            .find(|d| (d - cell.distance_m).abs() < 1e-9)
            .filter(|_| self.grid.azimuths_deg.contains(&cell.azimuth_deg))
            .ok_or_else(|| BankError::OffGrid {
                cell: format!("{} at {} m, {}°", class.name, cell.distance_m, cell.azimuth_deg),
            })?;
        let folder = self.cell_dir(class, CellId { distance_m, ..cell });
        let rec = CellRecordings {
            left: read_ear(&folder.join("left.npy"))?,
            right: read_ear(&folder.join("right.npy"))?,
        };
        require_same_rows(&folder, &rec)?;
        Ok(rec)
    }
}

/// Write every cell of `classes` from `source` in the authors' layout, so that a generated
/// bank can be read by the authors' code or shipped in place of theirs. Each cell is held to
/// the checks [`LayoutSource`] makes on reading, so that what is written always reads back.
pub fn write_layout(source: &dyn EchoSource, classes: &ClassRegistry, dir: &Path) -> Result<usize, BankError> {
    let mut written = 0;
    for cell in source.grid().cells(classes) {
        let class = classes.class(cell.class);
        let rec = source.recordings(class, cell)?;
        let folder = dir.join(cell.folder(class));
        require_same_rows(&folder, &rec)?;
        std::fs::create_dir_all(&folder).map_err(|e| layout_error(&folder, format!("cannot create folder: {e}")))?;
        for (ear, m) in EARS.into_iter().zip([&rec.left, &rec.right]) {
            let path = folder.join(ear);
            check_ear(m)
                .and_then(|()| npy::write(&path, m))
                .map_err(|e| file_error(&path, e))?;
            written += 1;
        }
    }
    Ok(written)
}

fn read_ear(path: &Path) -> Result<Matrix, BankError> {
    let m = npy::read(path).map_err(|e| file_error(path, e))?;
    check_ear(&m).map_err(|e| file_error(path, e))?;
    Ok(m)
}

/// Echo synthesis slices rows of exactly 7000 samples and sums them without further checks,
/// so a short row or a NaN must be stopped here, where the file can still be named.
fn check_ear(m: &Matrix) -> Result<(), NpyError> {
    m.require_shape(None, Some(SAMPLES))?;
    m.require_finite()
}

/// A repeat is one emission heard by both ears, so the two files must hold the same repeats.
fn require_same_rows(folder: &Path, rec: &CellRecordings) -> Result<(), BankError> {
    if rec.left.rows == rec.right.rows {
        return Ok(());
    }
    let reason = format!(
        "left and right differ in rows: left.npy has {}, right.npy has {}",
        rec.left.rows, rec.right.rows
    );
    Err(layout_error(folder, reason))
}

fn require_dir(path: &Path) -> Result<(), BankError> {
    match (path.is_dir(), path.exists()) {
        (true, _) => Ok(()),
        (false, true) => Err(layout_error(path, "not a folder")),
        (false, false) => Err(layout_error(path, "missing folder")),
    }
}

fn file_error(path: &Path, problem: NpyError) -> BankError {
    BankError::File {
        path: path.to_path_buf(),
        problem,
    }
}

fn layout_error(path: &Path, reason: impl Into<String>) -> BankError {
    BankError::Layout {
        path: path.to_path_buf(),
        reason: reason.into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::echo_bank::Ear;
    use std::fs;
    use tempfile::TempDir;

    fn grid() -> BankGrid {
        BankGrid {
            azimuths_deg: vec![-1, 0, 1],
        }
    }

    /// The pole at 0.25 and 0.5 m, the plant at 0.5 m: 12 cells with the background's 3.
    fn classes() -> ClassRegistry {
        use crate::classes::reference;
        let mut c = ClassRegistry::new();
        c.register(ObjectClass {
            distances_m: vec![0.25, 0.5],
            ..reference::pole()
        })
        .unwrap();
        c.register(ObjectClass {
            distances_m: vec![0.5],
            ..reference::plant()
        })
        .unwrap();
        c
    }

    /// 12 cells of 1 to 3 repeats, filled with pseudo-random bit patterns (every finite f64 is
    /// fair game, subnormals and -0.0 included) so that a lossy round trip cannot hide.
    struct Fixture {
        grid: BankGrid,
    }

    impl EchoSource for Fixture {
        fn describe(&self) -> String {
            "fixture".into()
        }

        fn grid(&self) -> &BankGrid {
            &self.grid
        }

        fn recordings(&self, _: &ObjectClass, cell: CellId) -> Result<CellRecordings, BankError> {
            let rows = 1 + cell.azimuth_deg.rem_euclid(3) as usize;
            let seed = cell.distance_m.to_bits() ^ ((cell.azimuth_deg as u64) << 32) ^ ((cell.class.0 as u64) << 48);
            Ok(CellRecordings {
                left: noise(rows, seed),
                right: noise(rows, !seed),
            })
        }
    }

    fn noise(rows: usize, seed: u64) -> Matrix {
        let data = (0..(rows * SAMPLES) as u64)
            .map(|i| {
                // splitmix64
                let mut z = seed.wrapping_add((i + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15));
                z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
                z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
                let v = f64::from_bits(z ^ (z >> 31));
                if v.is_finite() {
                    v
                } else {
                    -0.0
                }
            })
            .collect();
        Matrix {
            rows,
            columns: SAMPLES,
            data,
        }
    }

    fn fixture() -> Fixture {
        Fixture { grid: grid() }
    }

    fn written() -> TempDir {
        let tmp = tempfile::tempdir().unwrap();
        write_layout(&fixture(), &classes(), tmp.path()).unwrap();
        tmp
    }

    fn bits(m: &Matrix) -> (usize, usize, Vec<u64>) {
        (m.rows, m.columns, m.data.iter().map(|v| v.to_bits()).collect())
    }

    fn pole(distance_m: f64, azimuth_deg: i32) -> CellId {
        CellId {
            class: classes().resolve("pole").unwrap(),
            distance_m,
            azimuth_deg,
            aspect_deg: 0,
        }
    }

    /// The recordings of `cell` from `source`, its class looked up.
    fn read(source: &dyn EchoSource, cell: CellId) -> Result<CellRecordings, BankError> {
        let c = classes();
        source.recordings(c.class(cell.class), cell)
    }

    fn open(dir: &Path) -> Result<LayoutSource, BankError> {
        LayoutSource::open(dir, &classes(), grid())
    }

    fn expect_layout_error<T>(result: Result<T, BankError>, path: &Path, reason: &str) {
        match result {
            Err(BankError::Layout { path: p, reason: r }) if p == path && r.contains(reason) => {}
            Err(e) => panic!("expected {reason:?} at {}, got {e}", path.display()),
            Ok(_) => panic!("expected {reason:?} at {}, got Ok", path.display()),
        }
    }

    #[test]
    fn round_trip_is_bit_identical_for_every_cell() {
        let tmp = tempfile::tempdir().unwrap();
        let fixture = fixture();
        assert_eq!(write_layout(&fixture, &classes(), tmp.path()).unwrap(), 2 * 12);
        assert!(tmp.path().join("pole/0.25_-1.0/right.npy").is_file());
        assert!(tmp.path().join("planter/0.5_1.0/left.npy").is_file());
        assert!(tmp.path().join("background/0.0_0.0/left.npy").is_file());

        let source = open(tmp.path()).unwrap();
        assert_eq!(source.describe(), format!("layout:{}", tmp.path().display()));
        for cell in grid().cells(&classes()) {
            let (want, got) = (read(&fixture, cell).unwrap(), read(&source, cell).unwrap());
            for ear in [Ear::Left, Ear::Right] {
                assert_eq!(bits(got.ear(ear)), bits(want.ear(ear)), "{cell:?}, {ear:?}");
            }
        }
    }

    #[test]
    fn the_plant_folder_alias_is_read() {
        let tmp = written();
        fs::rename(tmp.path().join("planter"), tmp.path().join("plant")).unwrap();
        let source = open(tmp.path()).unwrap();
        let cell = CellId {
            class: classes().resolve("plant").unwrap(),
            distance_m: 0.5,
            azimuth_deg: 1,
            aspect_deg: 0,
        };
        let (want, got) = (read(&fixture(), cell).unwrap(), read(&source, cell).unwrap());
        assert_eq!(bits(&got.left), bits(&want.left));
        assert_eq!(bits(&got.right), bits(&want.right));
    }

    #[test]
    fn cells_off_the_grid_are_refused_and_near_ones_read_the_grid_folder() {
        let tmp = written();
        let source = open(tmp.path()).unwrap();
        assert!(matches!(read(&source, pole(0.75, 0)), Err(BankError::OffGrid { .. })));
        assert!(matches!(read(&source, pole(0.5, 7)), Err(BankError::OffGrid { .. })));
        assert!(matches!(
            read(&source, CellId::background(2)),
            Err(BankError::OffGrid { .. })
        ));
        assert_eq!(
            read(&source, pole(0.5 + 1e-12, 0)).unwrap(),
            read(&source, pole(0.5, 0)).unwrap()
        );
    }

    #[test]
    fn open_reports_a_missing_folder() {
        let tmp = written();
        let nowhere = tmp.path().join("nowhere");
        expect_layout_error(open(&nowhere), &nowhere, "missing folder");
        let a_file = tmp.path().join("background/0.0_0.0/left.npy");
        expect_layout_error(open(&a_file), &a_file, "not a folder");

        let cell = tmp.path().join("pole/0.5_1.0");
        fs::remove_dir_all(&cell).unwrap();
        let err = open(tmp.path());
        expect_layout_error(err, &cell, "missing folder");
    }

    #[test]
    fn open_reports_a_missing_right_npy() {
        let tmp = written();
        let path = tmp.path().join("planter/0.5_0.0/right.npy");
        fs::remove_file(&path).unwrap();
        expect_layout_error(open(tmp.path()), &path, "missing right.npy");
        // The first missing file in grid order is the one reported.
        let first = tmp.path().join("background/0.0_1.0/left.npy");
        fs::remove_file(&first).unwrap();
        expect_layout_error(open(tmp.path()), &first, "missing left.npy");
    }

    /// An npy file of float32, which numpy writes for `np.save(..., a.astype(np.float32))`.
    fn float32_npy(rows: usize, columns: usize) -> Vec<u8> {
        let mut header = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': ({rows}, {columns}), }}");
        while (10 + header.len() + 1) % 64 != 0 {
            header.push(' ');
        }
        header.push('\n');
        let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
        bytes.extend_from_slice(&(header.len() as u16).to_le_bytes());
        bytes.extend_from_slice(header.as_bytes());
        bytes.extend((0..rows * columns).flat_map(|i| (i as f32).to_le_bytes()));
        bytes
    }

    fn with_value(rows: usize, at: usize, value: f64) -> Vec<u8> {
        let mut m = Matrix {
            rows,
            columns: SAMPLES,
            data: vec![0.5; rows * SAMPLES],
        };
        m.data[at] = value;
        npy::to_bytes(&m)
    }

    type Check = fn(&NpyError) -> bool;

    #[test]
    fn malformed_files_are_refused_naming_the_file_and_the_problem() {
        let good = npy::to_bytes(&noise(2, 7));
        let cases: Vec<(&str, Vec<u8>, Check, &str)> = vec![
            (
                "left.npy",
                npy::to_bytes(&Matrix {
                    rows: 3,
                    columns: 100,
                    data: vec![0.0; 300],
                }),
                |e| matches!(e, NpyError::Shape { got: (3, 100), .. }),
                "shape (3, 100), expected N × 7000",
            ),
            (
                "right.npy",
                npy::to_bytes(&Matrix {
                    rows: 0,
                    columns: SAMPLES,
                    data: vec![],
                }),
                |e| matches!(e, NpyError::Shape { got: (0, 7000), .. }),
                "at least one row",
            ),
            (
                "left.npy",
                float32_npy(2, SAMPLES),
                |e| *e == NpyError::Dtype("<f4".into()),
                "dtype is <f4",
            ),
            (
                "right.npy",
                with_value(2, SAMPLES + 5, f64::NAN),
                |e| matches!(e, NpyError::NonFinite { row: 1, column: 5, value } if value.is_nan()),
                "row 1, column 5 is NaN",
            ),
            (
                "left.npy",
                with_value(1, 17, f64::NEG_INFINITY),
                |e| matches!(e, NpyError::NonFinite { row: 0, column: 17, value } if *value == f64::NEG_INFINITY),
                "row 0, column 17 is -inf",
            ),
            (
                "left.npy",
                good[..good.len() - 100].to_vec(),
                |e| matches!(e, NpyError::Truncated(_)),
                "truncated",
            ),
            (
                "right.npy",
                good[..40].to_vec(),
                |e| matches!(e, NpyError::Truncated(_)),
                "truncated",
            ),
            (
                "left.npy",
                b"pole 1.0 m, -3 deg\n".to_vec(),
                |e| *e == NpyError::NotNumpy,
                "not a numpy file",
            ),
            (
                "right.npy",
                Vec::new(),
                |e| *e == NpyError::NotNumpy,
                "not a numpy file",
            ),
        ];
        let tmp = written();
        let c = classes();
        let cells = grid().cells(&c);
        assert!(cases.len() < cells.len());
        for ((ear, bytes, _, _), cell) in cases.iter().zip(&cells) {
            fs::write(tmp.path().join(cell.folder(c.class(cell.class))).join(ear), bytes).unwrap();
        }

        let source = open(tmp.path()).unwrap();
        for ((ear, _, check, text), cell) in cases.iter().zip(&cells) {
            let path = tmp.path().join(cell.folder(c.class(cell.class))).join(ear);
            let err = read(&source, *cell).unwrap_err();
            assert!(
                matches!(&err, BankError::File { path: p, problem } if *p == path && check(problem)),
                "{err:?}"
            );
            let message = err.to_string();
            assert!(
                message.starts_with(&path.display().to_string()) && message.contains(text),
                "{message}"
            );
        }
        // The untouched cells still read.
        for cell in &cells[cases.len()..] {
            assert!(read(&source, *cell).is_ok(), "{cell:?}");
        }
    }

    #[test]
    fn left_and_right_with_different_row_counts_are_refused() {
        let tmp = written();
        let folder = tmp.path().join("pole/0.25_0.0");
        fs::write(folder.join("left.npy"), npy::to_bytes(&noise(1, 1))).unwrap();
        fs::write(folder.join("right.npy"), npy::to_bytes(&noise(2, 2))).unwrap();
        let source = open(tmp.path()).unwrap();
        let err = read(&source, pole(0.25, 0));
        expect_layout_error(err, &folder, "left.npy has 1, right.npy has 2");
    }

    #[test]
    fn write_layout_names_the_path_it_cannot_write() {
        let tmp = tempfile::tempdir().unwrap();
        let a_file = tmp.path().join("bank");
        fs::write(&a_file, "not a folder").unwrap();
        let err = write_layout(&fixture(), &classes(), &a_file);
        expect_layout_error(err, &a_file.join("background/0.0_-1.0"), "cannot create folder");
    }

    /// Every cell 3 × 100: what a misconfigured generator might produce.
    struct Short(BankGrid);

    impl EchoSource for Short {
        fn describe(&self) -> String {
            "short".into()
        }

        fn grid(&self) -> &BankGrid {
            &self.0
        }

        fn recordings(&self, _: &ObjectClass, _: CellId) -> Result<CellRecordings, BankError> {
            let m = Matrix {
                rows: 3,
                columns: 100,
                data: vec![0.0; 300],
            };
            Ok(CellRecordings {
                left: m.clone(),
                right: m,
            })
        }
    }

    #[test]
    fn write_layout_refuses_what_would_not_read_back() {
        let tmp = tempfile::tempdir().unwrap();
        let path = tmp.path().join("background/0.0_-1.0/left.npy");
        match write_layout(&Short(grid()), &classes(), tmp.path()) {
            Err(BankError::File {
                path: p,
                problem: NpyError::Shape { got: (3, 100), .. },
            }) => assert_eq!(p, path),
            other => panic!("{other:?}"),
        }
        assert!(!path.exists());
    }
}
