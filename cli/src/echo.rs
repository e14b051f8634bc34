//! `brooks echo`: inspect EchoVR's echoes from the command line.
//!
//! - `synth` writes raw recordings of one cell, as the microphone records them (emission leak,
//!   object echo, noise), in the `.npy` format of the measured echoes (rows = repeats, 7000
//!   samples at 300 kHz);
//! - `envelope` runs the cochlea (docs/reference-model.md §2) over every row of such a file;
//! - `bank export` writes a whole bank in the authors' layout (§1.2), from any of the three
//!   bank sources of §11.1.
//!
//! Thin: the bank sources, the cochlea and the `.npy` format are `brooks_worlds`'; this file
//! only parses, checks the user's numbers against the bank grid and prints.

use brooks_bat::{BankSpec, Bat};
use brooks_tasks::TaskRegistry;
use brooks_worlds::classes::{ClassId, ClassRegistry, ObjectClass};
use brooks_worlds::cochlea::{Cochlea, FULL_BINS};
use brooks_worlds::echo_bank::layout::write_layout;
use brooks_worlds::echo_bank::procedural::{ProceduralConfig, ProceduralSource};
use brooks_worlds::echo_bank::{BankGrid, CellId, Ear, EchoSource};
use brooks_worlds::npy::{self, Matrix};
use brooks_worlds::waveform::{METRES_PER_SAMPLE, SAMPLES};
use serde::Serialize;
use std::error::Error;
use std::path::PathBuf;

type Result<T> = std::result::Result<T, Box<dyn Error>>;

#[derive(clap::Args)]
pub struct EchoArgs {
    #[command(subcommand)]
    command: EchoCommand,
}

#[derive(clap::Subcommand)]
enum EchoCommand {
    /// Write N raw recordings of one object (or of the background) at one distance and azimuth
    /// as an N × 7000 float64 .npy, the format of the measured echoes.
    Synth(SynthArgs),
    /// Run the cochlea (docs/reference-model.md §2) over every row of an N × 7000 .npy and print the
    /// 56 raw envelope bins and the 50-value observation of each row.
    Envelope(EnvelopeArgs),
    /// Whole echo banks (docs/reference-model.md §1.2 grid).
    Bank(BankArgs),
}

#[derive(clap::Args)]
struct BankArgs {
    #[command(subcommand)]
    command: BankCommand,
}

#[derive(clap::Subcommand)]
enum BankCommand {
    /// Write every cell of a bank in the authors' layout `<class>/<DIST>_<AZ>/{left,right}.npy`.
    /// The procedural bank at 5 repeats is about 1 GB (3640 files).
    Export(ExportArgs),
}

/// The microphones; positive azimuths (left) are louder in the left one (§11.6).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum EarArg {
    Left,
    Right,
}

impl From<EarArg> for Ear {
    fn from(e: EarArg) -> Self {
        match e {
            EarArg::Left => Ear::Left,
            EarArg::Right => Ear::Right,
        }
    }
}

#[derive(clap::Args)]
struct SynthArgs {
    /// Bank: procedural (any distance ≥ 0 m), measured:DIR or layout:DIR (reference grid only:
    /// pole 0.25–2.5 m, plant 0.5–2.5 m in 0.25 m steps, docs/reference-model.md §1.2).
    #[arg(long, value_name = "BANK", default_value = "procedural")]
    bank: BankSpec,
    /// Object class, by registered name (pole, plant, …), or background.
    #[arg(long, value_name = "CLASS")]
    class: String,
    /// Distance of the object from the head, m (required but for the background).
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    distance: Option<f64>,
    /// The head's bearing from the object's opening axis, whole degrees, for a class that
    /// sounds different from different sides (the nearest recorded aspect is used).
    #[arg(long, value_name = "DEG", default_value_t = 0.0, allow_negative_numbers = true)]
    aspect: f64,
    /// Azimuth of the object, whole degrees in −45…45, positive = left (the grid's 1° steps).
    #[arg(long, value_name = "DEG", default_value_t = 0.0, allow_negative_numbers = true)]
    azimuth: f64,
    /// Number of repeats (rows) to write; measured and layout banks have a fixed number.
    #[arg(long, value_name = "N", default_value_t = 5)]
    repeats: usize,
    /// Microphone.
    #[arg(long, value_enum, default_value_t = EarArg::Left)]
    ear: EarArg,
    /// Seed of the procedural bank (ignored for measured and layout banks, which are files).
    #[arg(long, value_name = "S", default_value_t = 1)]
    seed: u64,
    /// Output file (.npy, float64, repeats × 7000).
    #[arg(long, value_name = "FILE.npy")]
    out: PathBuf,
}

#[derive(clap::Args)]
struct EnvelopeArgs {
    /// An N × 7000 float64 .npy of raw recordings (e.g. from `brooks echo synth`).
    #[arg(value_name = "FILE.npy")]
    file: PathBuf,
    /// Print exactly one JSON line: {"rows":[{"envelope":[56 raw bins],"observation":[50 values]}, …]}.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args)]
struct ExportArgs {
    /// Bank: procedural, measured:DIR or layout:DIR.
    #[arg(long, value_name = "BANK")]
    bank: BankSpec,
    /// Seed of the procedural bank (ignored for measured and layout banks).
    #[arg(long, value_name = "S", default_value_t = 1)]
    seed: u64,
    /// Repeats per cell of the procedural bank (ignored for measured and layout banks, whose
    /// files fix it).
    #[arg(long, value_name = "N", default_value_t = 5)]
    repeats: usize,
    /// Output folder (created if needed).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
}

pub fn run(args: &EchoArgs, tasks: &TaskRegistry) -> Result<()> {
    match &args.command {
        EchoCommand::Synth(a) => synth(a, tasks),
        EchoCommand::Envelope(a) => envelope(a),
        EchoCommand::Bank(BankArgs {
            command: BankCommand::Export(a),
        }) => export(a),
    }
}

/// Integer degrees within the grid's −45…45 (docs/reference-model.md §1.2): every bank source, the
/// procedural one included, keys its cells by whole degrees.
fn azimuth_deg(azimuth: f64, grid: &BankGrid) -> std::result::Result<i32, String> {
    let (lo, hi) = (
        grid.azimuths_deg.iter().copied().min().unwrap_or(0),
        grid.azimuths_deg.iter().copied().max().unwrap_or(0),
    );
    if !azimuth.is_finite() || azimuth.fract() != 0.0 {
        return Err(format!(
            "--azimuth {azimuth}: must be a whole number of degrees (the bank's azimuths are in 1° steps)"
        ));
    }
    if azimuth < lo as f64 || azimuth > hi as f64 {
        return Err(format!(
            "--azimuth {azimuth}: outside the bank's field of {lo}…{hi}° (docs/reference-model.md §1.2)"
        ));
    }
    Ok(azimuth as i32)
}

/// The distance of a non-background cell: any finite value ≥ 0 for the procedural bank; a
/// distance of the class's grid (§1.2) for file banks, returned as the grid spells it.
fn distance_m(class: &ObjectClass, distance: Option<f64>, bank: &BankSpec) -> std::result::Result<f64, String> {
    if class.name == "background" {
        return Ok(0.0);
    }
    let name = &class.name;
    let d = distance.ok_or_else(|| format!("--distance is required for a {name}"))?;
    if !d.is_finite() || d < 0.0 {
        return Err(format!("--distance {d}: must be a finite number of metres ≥ 0"));
    }
    if *bank == BankSpec::Procedural {
        return Ok(d);
    }
    let on_grid = &class.distances_m;
    on_grid.iter().copied().find(|g| (g - d).abs() < 1e-9).ok_or_else(|| {
        let list: Vec<String> = on_grid.iter().map(|g| g.to_string()).collect();
        format!(
            "{name} at {d} m is not on the grid of {bank} (docs/reference-model.md §1.2): \
             {name} distances are {} m; use --bank procedural for other distances",
            list.join(", ")
        )
    })
}

/// A class by the name given on the command line.
fn class_of(classes: &ClassRegistry, name: &str) -> Result<ClassId> {
    Ok(classes.resolve(name)?)
}

/// A file bank, opened and validated (§11.1).
fn open_file_bank(bank: &BankSpec, classes: &ClassRegistry) -> Result<Box<dyn EchoSource>> {
    match bank {
        BankSpec::Procedural => Err("internal: the procedural bank is not a file bank".into()),
        bank => Ok(bank.source(classes, ProceduralConfig::default())?),
    }
}

/// The classes `brooks echo synth` renders: every class of every task this program serves
/// (the reference bat's pole and plant, the nectar bat's flower, a user's own), the first
/// task's registration winning where two tasks register a name.
fn synth_classes(tasks: &TaskRegistry) -> Result<ClassRegistry> {
    let mut all: Option<ClassRegistry> = None;
    for task in tasks.iter() {
        let classes = task.classes()?;
        let Some(merged) = all.as_mut() else {
            all = Some(classes.as_ref().clone());
            continue;
        };
        for (_, class) in classes.iter() {
            if merged.id(&class.name).is_none() {
                merged.register(class.clone())?;
            }
        }
    }
    Ok(all.unwrap_or_default())
}

fn synth(a: &SynthArgs, tasks: &TaskRegistry) -> Result<()> {
    let grid = BankGrid::reference();
    let classes = &synth_classes(tasks)?;
    let id = class_of(classes, &a.class)?;
    let class = classes.class(id);
    if !a.aspect.is_finite() {
        return Err(format!("--aspect {}: must be a finite number of degrees", a.aspect).into());
    }
    let cell = CellId {
        class: id,
        distance_m: distance_m(class, a.distance, &a.bank)?,
        azimuth_deg: azimuth_deg(a.azimuth, &grid)?,
        aspect_deg: class.nearest_aspect(a.aspect),
    };
    if a.repeats == 0 {
        return Err("--repeats must be at least 1".into());
    }
    let ear = Ear::from(a.ear);
    let (m, describe) = match &a.bank {
        BankSpec::Procedural => {
            let source = ProceduralSource::new(ProceduralConfig {
                seed: a.seed,
                repeats: a.repeats,
                ..Default::default()
            });
            let data = (0..a.repeats)
                .flat_map(|r| source.recording(class, cell, r, ear == Ear::Left))
                .collect();
            let m = Matrix {
                rows: a.repeats,
                columns: SAMPLES,
                data,
            };
            (m, source.describe())
        }
        bank => {
            let source = open_file_bank(bank, classes)?;
            let recordings = source.recordings(class, cell).map_err(|e| format!("{bank}: {e}"))?;
            let all = recordings.ear(ear);
            if a.repeats > all.rows {
                let plural = if all.rows == 1 { "" } else { "s" };
                return Err(format!(
                    "{bank} has {} repeat{plural} per cell; --repeats {} asks for more",
                    all.rows, a.repeats
                )
                .into());
            }
            let data = all
                .data
                .get(..a.repeats * all.columns)
                .ok_or_else(|| format!("{bank}: {}: fewer samples than its shape says", cell.describe(classes)))?;
            let m = Matrix {
                rows: a.repeats,
                columns: all.columns,
                data: data.to_vec(),
            };
            (m, source.describe())
        }
    };
    npy::write(&a.out, &m).map_err(|e| format!("{}: {e}", a.out.display()))?;
    let ear_name = match ear {
        Ear::Left => "left",
        Ear::Right => "right",
    };
    println!(
        "wrote {} × {} recordings of {}, {ear_name} ear, from {describe} to {}",
        m.rows,
        m.columns,
        cell.describe(classes),
        a.out.display()
    );
    Ok(())
}

/// The cochlea's output for one recording: the 56 raw block means (before the 0.75 quiet
/// threshold) and the percept (the first 50, thresholded and divided by 5.73), §2.
#[derive(Serialize)]
struct RowEnvelope {
    envelope: Vec<f64>,
    observation: Vec<f64>,
}

#[derive(Serialize)]
struct Envelopes {
    rows: Vec<RowEnvelope>,
}

fn envelope(a: &EnvelopeArgs) -> Result<()> {
    let name = a.file.display();
    let m = npy::read(&a.file).map_err(|e| format!("{name}: {e}"))?;
    m.require_shape(None, Some(SAMPLES))
        .and_then(|()| m.require_finite())
        .map_err(|e| format!("{name}: {e}"))?;
    let mut cochlea = Cochlea::default();
    let bins = cochlea.config().bins.min(FULL_BINS);
    let mut rows = Vec::with_capacity(m.rows);
    for r in 0..m.rows {
        let signal = m.row(r).ok_or_else(|| format!("{name}: row {r} is missing"))?;
        let raw = cochlea.raw_envelope(signal);
        // Inputs far beyond the recordings' range (|x| ≈ 1e3) could overflow the IIR filters:
        // refuse rather than print `null` in the JSON.
        if let Some(bin) = raw.iter().position(|v| !v.is_finite()) {
            return Err(format!("{name}: row {r}: the cochlea's output overflows at bin {bin}").into());
        }
        let observation = raw[..bins].iter().map(|v| cochlea.observe(*v)).collect();
        rows.push(RowEnvelope {
            envelope: raw.to_vec(),
            observation,
        });
    }
    if a.json {
        println!("{}", serde_json::to_string(&Envelopes { rows })?);
        return Ok(());
    }
    let c = cochlea.config();
    let bin_m = c.block_samples as f64 * METRES_PER_SAMPLE;
    println!(
        "{name}: {} × {SAMPLES}; bins of {} samples ({bin_m:.4} m); observation = first {bins} bins, \
         < {} → 0, ÷ {}",
        m.rows, c.block_samples, c.quiet_threshold, c.normaliser
    );
    println!("  row   max raw   at bin (m)   bins heard   sum of observation");
    for (r, row) in rows.iter().enumerate() {
        let (at, max) = row
            .envelope
            .iter()
            .copied()
            .enumerate()
            .fold(
                (0, f64::NEG_INFINITY),
                |best, (i, v)| if v > best.1 { (i, v) } else { best },
            );
        let heard = row.observation.iter().filter(|v| **v > 0.0).count();
        let sum: f64 = row.observation.iter().sum();
        println!(
            "{r:>5} {max:>9.3} {at:>6} ({:.2}) {heard:>9}/{bins} {sum:>14.3}",
            at as f64 * bin_m
        );
    }
    Ok(())
}

fn export(a: &ExportArgs) -> Result<()> {
    let bat = Bat::reference()?;
    let classes = &bat.catalog.classes;
    let source: Box<dyn EchoSource> = match &a.bank {
        BankSpec::Procedural => {
            if a.repeats == 0 {
                return Err("--repeats must be at least 1".into());
            }
            Box::new(ProceduralSource::new(ProceduralConfig {
                seed: a.seed,
                repeats: a.repeats,
                ..Default::default()
            }))
        }
        bank => open_file_bank(bank, classes)?,
    };
    let cells = source.grid().cells(classes).len();
    let written = write_layout(source.as_ref(), classes, &a.out).map_err(|e| format!("export of {}: {e}", a.bank))?;
    println!(
        "wrote {written} files ({cells} cells × 2 ears) from {} to {}",
        source.describe(),
        a.out.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn azimuths_are_whole_degrees_within_the_field() {
        let g = BankGrid::reference();
        assert_eq!(azimuth_deg(0.0, &g), Ok(0));
        assert_eq!(azimuth_deg(-45.0, &g), Ok(-45));
        assert_eq!(azimuth_deg(45.0, &g), Ok(45));
        assert!(azimuth_deg(45.5, &g).unwrap_err().contains("whole number"));
        assert!(azimuth_deg(f64::NAN, &g).unwrap_err().contains("whole number"));
        assert!(azimuth_deg(50.0, &g).unwrap_err().contains("-45…45"));
        assert!(azimuth_deg(-46.0, &g).unwrap_err().contains("-45…45"));
    }

    #[test]
    fn file_banks_take_only_grid_distances() {
        let bat = Bat::reference().unwrap();
        let c = &bat.catalog.classes;
        let class = |name: &str| c.class(c.resolve(name).unwrap()).clone();
        let (pole, plant, background) = (class("pole"), class("plant"), class("background"));
        let layout = BankSpec::Layout("x".into());
        assert_eq!(distance_m(&pole, Some(1.1), &BankSpec::Procedural), Ok(1.1));
        assert_eq!(distance_m(&pole, Some(0.0), &BankSpec::Procedural), Ok(0.0));
        assert_eq!(distance_m(&pole, Some(0.25), &layout), Ok(0.25));
        assert_eq!(distance_m(&plant, Some(1.0 + 1e-12), &layout), Ok(1.0));
        let err = distance_m(&plant, Some(0.25), &layout).unwrap_err();
        assert!(err.contains("0.5, 0.75, 1, 1.25, 1.5, 1.75, 2, 2.25, 2.5 m"), "{err}");
        assert!(distance_m(&pole, Some(-1.0), &BankSpec::Procedural).is_err());
        assert!(distance_m(&pole, None, &BankSpec::Procedural).is_err());
        assert_eq!(distance_m(&background, Some(7.0), &layout), Ok(0.0));
        assert_eq!(distance_m(&background, None, &layout), Ok(0.0));
        assert!(class_of(c, "flower")
            .unwrap_err()
            .to_string()
            .contains("registered: pole, plant"));
        let with_flower = synth_classes(crate::App::new().tasks()).unwrap();
        let flower = with_flower.class(class_of(&with_flower, "flower").unwrap());
        assert!(flower.is_oriented());
    }
}
