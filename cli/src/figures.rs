//! The figures of `brooks reproduce`: pure functions from plain data to a PNG and an SVG.
//!
//! Each function takes a *stem* (a path without extension) and writes `<stem>.png` and
//! `<stem>.svg`, returning both paths. The PNG is drawn by plotters' bitmap backend with the
//! embedded DejaVu Sans (`assets/fonts/DejaVuSans.ttf`, Bitstream Vera licence, see
//! `assets/fonts/LICENSE-DejaVu.txt`), so no system font is needed; the SVG names the
//! `sans-serif` family and leaves the font to the viewer.
//!
//! No input panics: empty data, NaN or infinite values, zero-width ranges and all-`None` maps
//! give a picture (with "no data" where there is nothing to show); lengths that do not match
//! and impossible cell sizes give a [`FigureError::Data`] naming the file.

use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Distance covered by one envelope bin (m): 50 bins reach ≈ 3.54 m, as in `brooks-worlds`.
pub const ENVELOPE_BIN_M: f64 = 0.070_833;

/// Size of the outcome-bar, heat-map and learning-curve figures (px).
pub const FIGURE_SIZE: (u32, u32) = (900, 600);
/// Size of the episode figure (px): three stacked panels.
pub const EPISODE_SIZE: (u32, u32) = (900, 1000);

/// Grouped outcome bars, like the paper's Fig. 7/9/10: one group per category, `ours` and
/// `paper` are fractions (0–1) drawn as percent.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct OutcomeBars {
    pub title: String,
    pub categories: Vec<String>,
    /// One fraction per category (same length as `categories`).
    pub ours: Vec<f64>,
    /// One per category, or empty when the paper gives none; `None` draws no paper bar.
    pub paper: Vec<Option<f64>>,
}

/// A map in metres with cells coloured on a continuous scale.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HeatMap {
    pub title: String,
    pub x_range_m: (f64, f64),
    pub y_range_m: (f64, f64),
    pub cell_m: f64,
    /// Rows of cells from `y_min` upward, each row from `x_min` rightward; `None` = no data.
    pub values: Vec<Vec<Option<f64>>>,
    /// Values mapped to the ends of the colour scale (non-finite: taken from the data).
    pub value_range: (f64, f64),
    pub colour_label: String,
    pub plants: Vec<(f64, f64)>,
    /// Labelled points, e.g. the food and the start.
    pub marks: Vec<(f64, f64, String)>,
}

/// One episode, like the paper's Fig. 5: both ears' envelopes over steps, and Q_ap − Q_av.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EpisodeFigure {
    pub title: String,
    /// One envelope (50 bins) per step.
    pub left: Vec<Vec<f64>>,
    pub right: Vec<Vec<f64>>,
    /// Q_approach − Q_avoid per step.
    pub q_difference: Vec<Option<f64>>,
    /// The agent's loops, in order.
    pub loops: Vec<String>,
    /// The loop (index into `loops`) that drove at each step; `None` after fusion. Every loop
    /// but the first (the bat's default, avoid) is shaded in a colour of its own.
    pub driver: Vec<Option<usize>>,
}

/// Average return versus iteration, with the paper's anchor points and the phase starts.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LearningCurve {
    pub title: String,
    pub iterations: Vec<u64>,
    /// One per iteration.
    pub average_return: Vec<f64>,
    pub phase_starts: Vec<(u64, String)>,
    pub paper: Vec<(u64, f64)>,
}

/// Why a figure was not written; every message names the file.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    #[error("{}: a figure stem needs a file name", .path.display())]
    Stem { path: PathBuf },
    #[error("{}: cannot create its folder: {source}", .path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: the embedded font (DejaVu Sans) cannot be loaded", .path.display())]
    Font { path: PathBuf },
    #[error("{}: {message}", .path.display())]
    Data { path: PathBuf, message: String },
    #[error("{}: drawing failed: {message}", .path.display())]
    Draw { path: PathBuf, message: String },
}

/// Writes the outcome bars to `<stem>.png` and `<stem>.svg`.
pub fn outcome_bars(stem: &Path, bars: &OutcomeBars) -> Result<Vec<PathBuf>, FigureError> {
    let (png, _) = output_paths(stem)?;
    let n = bars.categories.len();
    if bars.ours.len() != n {
        return Err(data_error(
            &png,
            format!("{n} categories but {} values of ours", bars.ours.len()),
        ));
    }
    if !bars.paper.is_empty() && bars.paper.len() != n {
        return Err(data_error(
            &png,
            format!("{n} categories but {} values of the paper", bars.paper.len()),
        ));
    }
    let percent = |v: f64| Some(v * 100.0).filter(|p| plottable(*p));
    let ours: Vec<Option<f64>> = bars.ours.iter().map(|&v| percent(v)).collect();
    let paper: Vec<Option<f64>> = (0..n)
        .map(|i| bars.paper.get(i).copied().flatten().and_then(percent))
        .collect();
    let (lo, hi) = bounds(ours.iter().chain(&paper).flatten().copied()).unwrap_or((0.0, 100.0));
    let y = (lo.min(0.0), hi.max(100.0));
    let y = padded(usable(y.0, y.1), if y.0 < 0.0 { 0.08 } else { 0.0 }, 0.08);
    let figure = BarsFigure {
        title: bars.title.clone(),
        categories: bars.categories.clone(),
        any_paper: paper.iter().any(Option::is_some),
        ours,
        paper,
        y: usable(y.0, y.1),
    };
    render(stem, FIGURE_SIZE, &figure)
}

/// Writes the heat map to `<stem>.png` and `<stem>.svg`.
pub fn heat_map(stem: &Path, map: &HeatMap) -> Result<Vec<PathBuf>, FigureError> {
    let (png, _) = output_paths(stem)?;
    if !(map.cell_m.is_finite() && map.cell_m > 0.0) {
        return Err(data_error(
            &png,
            format!("the cell size must be a positive length in metres, not {}", map.cell_m),
        ));
    }
    let finite_values = map.values.iter().flatten().flatten().copied();
    let (lo, hi) = map.value_range;
    let scale = if plottable(lo) && plottable(hi) {
        usable(lo, hi)
    } else {
        bounds(finite_values.clone()).map_or((0.0, 1.0), |(lo, hi)| usable(lo, hi))
    };
    let figure = HeatFigure {
        map,
        x: usable(map.x_range_m.0, map.x_range_m.1),
        y: usable(map.y_range_m.0, map.y_range_m.1),
        scale: Scale {
            lo: scale.0,
            hi: scale.1,
        },
        has_data: finite_values.clone().any(plottable),
    };
    render(stem, FIGURE_SIZE, &figure)
}

/// Writes the episode figure (left ear, right ear, Q_ap − Q_av) to `<stem>.png` and `<stem>.svg`.
pub fn episode(stem: &Path, figure: &EpisodeFigure) -> Result<Vec<PathBuf>, FigureError> {
    output_paths(stem)?;
    let steps = figure
        .left
        .len()
        .max(figure.right.len())
        .max(figure.q_difference.len())
        .max(figure.driver.len());
    let bins = figure.left.iter().chain(&figure.right).map(Vec::len).max().unwrap_or(0);
    let all = figure.left.iter().chain(&figure.right).flatten().copied();
    let scale = bounds(all).map_or((0.0, 1.0), |(lo, hi)| usable(lo.min(0.0), hi));
    let q = bounds(figure.q_difference.iter().flatten().copied()).unwrap_or((0.0, 0.0));
    let q = usable(q.0.min(-0.5), q.1.max(0.5));
    let q = padded(q, 0.08, 0.08);
    let prepared = EpisodeDrawing {
        title: figure.title.clone(),
        steps,
        bins,
        left: image_columns(&figure.left, steps, bins),
        right: image_columns(&figure.right, steps, bins),
        scale: Scale {
            lo: scale.0,
            hi: scale.1,
        },
        q: figure
            .q_difference
            .iter()
            .map(|v| v.filter(|v| plottable(*v)))
            .collect(),
        q_range: q,
        loops: figure.loops.clone(),
        driver: figure.driver.clone(),
    };
    render(stem, EPISODE_SIZE, &prepared)
}

/// Writes the learning curve to `<stem>.png` and `<stem>.svg`.
pub fn learning_curve(stem: &Path, curve: &LearningCurve) -> Result<Vec<PathBuf>, FigureError> {
    let (png, _) = output_paths(stem)?;
    if curve.iterations.len() != curve.average_return.len() {
        return Err(data_error(
            &png,
            format!(
                "{} iterations but {} average returns",
                curve.iterations.len(),
                curve.average_return.len()
            ),
        ));
    }
    // Precision loss past 2^53 iterations is irrelevant for a plot.
    #[allow(clippy::cast_precision_loss)]
    let it = |i: u64| i as f64;
    let ours: Vec<(f64, f64)> = curve
        .iterations
        .iter()
        .zip(&curve.average_return)
        .map(|(&i, &r)| (it(i), r))
        .collect();
    let paper: Vec<(f64, f64)> = curve
        .paper
        .iter()
        .map(|&(i, r)| (it(i), r))
        .filter(|(_, r)| plottable(*r))
        .collect();
    let phases: Vec<(f64, String)> = curve
        .phase_starts
        .iter()
        .map(|(i, name)| (it(*i), name.clone()))
        .collect();
    let xs = ours
        .iter()
        .filter(|(_, r)| plottable(*r))
        .map(|p| p.0)
        .chain(paper.iter().map(|p| p.0));
    let x = bounds(xs.chain(phases.iter().map(|p| p.0))).unwrap_or((0.0, 1.0));
    let x = usable(x.0, x.1);
    let x = padded(x, 0.03, 0.03);
    let y = bounds(ours.iter().map(|p| p.1).chain(paper.iter().map(|p| p.1))).unwrap_or((0.0, 1.0));
    let y = usable(y.0, y.1);
    let y = padded(y, 0.06, 0.06);
    let has_data = ours.iter().any(|p| plottable(p.1)) || !paper.is_empty();
    let figure = CurveFigure {
        title: curve.title.clone(),
        ours,
        paper,
        phases,
        x,
        y,
        has_data,
    };
    render(stem, FIGURE_SIZE, &figure)
}

// ----------------------------------------------------------------------------------------
// Rendering both files.

type DrawError<DB> = DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>;
type Drawn<DB> = Result<(), DrawError<DB>>;
type Area<DB> = DrawingArea<DB, Shift>;

/// A figure ready to draw on any backend (the root area is the whole picture).
trait Figure {
    fn draw<DB: DrawingBackend>(&self, root: &Area<DB>) -> Drawn<DB>;
}

static DEJAVU_SANS: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
const FAMILY: &str = "sans-serif";

/// Registers the embedded font as plotters' `sans-serif` (once per process).
fn embedded_font() -> bool {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    *REGISTERED.get_or_init(|| plotters::style::register_font(FAMILY, FontStyle::Normal, DEJAVU_SANS).is_ok())
}

fn output_paths(stem: &Path) -> Result<(PathBuf, PathBuf), FigureError> {
    if stem.file_name().is_none() {
        return Err(FigureError::Stem {
            path: stem.to_path_buf(),
        });
    }
    let with = |extension: &str| {
        let mut name = stem.as_os_str().to_owned();
        name.push(".");
        name.push(extension);
        PathBuf::from(name)
    };
    Ok((with("png"), with("svg")))
}

fn data_error(path: &Path, message: String) -> FigureError {
    FigureError::Data {
        path: path.to_path_buf(),
        message,
    }
}

fn render(stem: &Path, size: (u32, u32), figure: &impl Figure) -> Result<Vec<PathBuf>, FigureError> {
    let (png, svg) = output_paths(stem)?;
    if let Some(folder) = png.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(folder).map_err(|source| FigureError::Io {
            path: png.clone(),
            source,
        })?;
    }
    if !embedded_font() {
        return Err(FigureError::Font { path: png });
    }
    let failed = |path: &Path| {
        let path = path.to_path_buf();
        move |e: String| FigureError::Draw { path, message: e }
    };
    {
        let root = BitMapBackend::new(&png, size).into_drawing_area();
        draw_and_present(&root, figure).map_err(failed(&png))?;
    }
    {
        let root = SVGBackend::new(&svg, size).into_drawing_area();
        draw_and_present(&root, figure).map_err(failed(&svg))?;
    }
    Ok(vec![png, svg])
}

fn draw_and_present<DB: DrawingBackend>(root: &Area<DB>, figure: &impl Figure) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    figure.draw(root).map_err(|e| e.to_string())?;
    root.present().map_err(|e| e.to_string())
}

// ----------------------------------------------------------------------------------------
// Shared pieces: colours, ranges, ticks, text, legend, colour bar.

const BROOKS: RGBColor = RGBColor(31, 119, 180);
const PAPER: RGBColor = RGBColor(255, 127, 14);
/// Shades of the loops that drove, from the second loop on (the first is left unshaded):
/// the bat's approach loop gets the green of the paper's figure.
const LOOP_SHADES: [RGBColor; 5] = [
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(23, 190, 207),
    RGBColor(188, 189, 34),
];

/// The shade of loop `index` (the first loop has none).
fn loop_shade(index: usize) -> Option<RGBColor> {
    index.checked_sub(1).map(|i| LOOP_SHADES[i % LOOP_SHADES.len()])
}
const GRID: RGBColor = RGBColor(225, 225, 225);
const GREY: RGBColor = RGBColor(120, 120, 120);
const DARK: RGBColor = RGBColor(30, 30, 30);
const MARK_COLOURS: [RGBColor; 4] = [
    RGBColor(214, 39, 40),
    RGBColor(255, 255, 255),
    RGBColor(227, 119, 194),
    RGBColor(255, 127, 14),
];

/// Viridis at t = 0, 0.1, …, 1 (dark blue → yellow).
const VIRIDIS: [(u8, u8, u8); 11] = [
    (68, 1, 84),
    (72, 36, 117),
    (65, 68, 135),
    (53, 95, 141),
    (42, 120, 142),
    (33, 145, 140),
    (34, 168, 132),
    (68, 191, 112),
    (122, 209, 81),
    (189, 223, 38),
    (253, 231, 37),
];

fn viridis(t: f64) -> RGBColor {
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
    let x = t * 10.0;
    // x is in [0, 10]: the cast cannot truncate or wrap.
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let i = (x.floor() as usize).min(9);
    #[allow(clippy::cast_precision_loss)]
    let f = x - i as f64;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let mix = |p: u8, q: u8| {
        (f64::from(p) + f * (f64::from(q) - f64::from(p)))
            .round()
            .clamp(0.0, 255.0) as u8
    };
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// A continuous colour scale from `lo` to `hi` (`hi > lo`, both finite).
#[derive(Clone, Copy, Debug)]
struct Scale {
    lo: f64,
    hi: f64,
}

impl Scale {
    fn colour(self, v: f64) -> Option<RGBColor> {
        plottable(v).then(|| viridis((v - self.lo) / (self.hi - self.lo)))
    }
}

/// Values beyond ±1e300 are treated like NaN: they would overflow the plot's arithmetic.
const LIMIT: f64 = 1e300;

fn plottable(v: f64) -> bool {
    v.is_finite() && v.abs() <= LIMIT
}

/// Minimum and maximum of the plottable values, if any.
fn bounds(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    values.into_iter().filter(|v| plottable(*v)).fold(None, |acc, v| {
        Some(acc.map_or((v, v), |(lo, hi): (f64, f64)| (lo.min(v), hi.max(v))))
    })
}

/// A range plotters can draw: plottable, ordered, of positive finite width.
fn usable(lo: f64, hi: f64) -> (f64, f64) {
    let (lo, hi) = if lo <= hi { (lo, hi) } else { (hi, lo) };
    if !(plottable(lo) && plottable(hi) && (hi - lo).is_finite()) {
        return (0.0, 1.0);
    }
    if hi - lo <= 1e-9 * lo.abs().max(1.0) {
        let half = (lo.abs() * 0.05).max(0.5);
        return (lo - half, hi + half);
    }
    (lo, hi)
}

/// A usable range widened by fractions of its width below and above (unchanged if that overflows).
fn padded((lo, hi): (f64, f64), below: f64, above: f64) -> (f64, f64) {
    let width = hi - lo;
    let (a, b) = (lo - below * width, hi + above * width);
    if a.is_finite() && b.is_finite() && (b - a).is_finite() {
        (a, b)
    } else {
        (lo, hi)
    }
}

/// A tick label with as many decimals as the axis span calls for, without trailing zeros.
fn tick_label(v: f64, span: f64) -> String {
    let decimals = if span.is_finite() && span > 0.0 {
        (2.0 - span.log10().floor()).clamp(0.0, 8.0)
    } else {
        2.0
    };
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let decimals = decimals as usize;
    let text = format!("{v:.decimals$}");
    let text = if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        text
    };
    if text == "-0" {
        "0".to_string()
    } else {
        text
    }
}

/// Labels whole numbers only (for step axes).
fn integer_label(v: f64) -> String {
    if (v - v.round()).abs() < 1e-6 {
        let text = format!("{:.0}", v.round());
        if text == "-0" {
            "0".to_string()
        } else {
            text
        }
    } else {
        String::new()
    }
}

fn font(size: f64) -> TextStyle<'static> {
    TextStyle::from((FAMILY, size).into_font())
}

fn anchored(size: f64, h: HPos, v: VPos) -> TextStyle<'static> {
    font(size).pos(Pos::new(h, v))
}

fn text_width<DB: DrawingBackend>(area: &Area<DB>, text: &str, style: &TextStyle) -> Result<i32, DrawError<DB>> {
    let (w, _) = area.estimate_text_size(text, style)?;
    Ok(i32::try_from(w).unwrap_or(i32::MAX))
}

fn px(v: u32) -> i32 {
    i32::try_from(v).unwrap_or(i32::MAX)
}

/// Draws the title (shrunk to fit the width) and returns the area below it.
fn titled<DB: DrawingBackend>(root: &Area<DB>, title: &str) -> Result<Area<DB>, DrawError<DB>> {
    if title.trim().is_empty() {
        return Ok(root.clone());
    }
    let (w, _) = root.dim_in_pixel();
    let full = text_width(root, title, &font(24.0))?;
    let room = f64::from(px(w) - 30);
    let size = if full > 0 && f64::from(full) > room {
        (24.0 * room / f64::from(full)).max(10.0)
    } else {
        24.0
    };
    root.margin(8, 0, 0, 0).titled(title, font(size))
}

/// "no data", centred on a pixel rectangle of the root.
fn no_data<DB: DrawingBackend>(root: &Area<DB>, (x, y): (Range<i32>, Range<i32>)) -> Drawn<DB> {
    let centre = ((x.start + x.end) / 2, (y.start + y.end) / 2);
    let style = anchored(22.0, HPos::Center, VPos::Center).color(&GREY);
    let (w, h) = root.estimate_text_size("no data", &style)?;
    let (w, h) = (px(w) / 2 + 8, px(h) / 2 + 5);
    root.draw(&Rectangle::new(
        [(centre.0 - w, centre.1 - h), (centre.0 + w, centre.1 + h)],
        WHITE.filled(),
    ))?;
    root.draw(&Text::new("no data", centre, style))
}

enum Swatch {
    Bar(RGBColor),
    Line(RGBColor),
    Dashed(RGBColor),
    Marker(RGBColor),
    Band(RGBColor),
}

/// A one-row legend, right-aligned in `area`.
fn legend<DB: DrawingBackend>(area: &Area<DB>, entries: &[(Swatch, &str)]) -> Drawn<DB> {
    let style = anchored(16.0, HPos::Left, VPos::Center);
    let (w, h) = area.dim_in_pixel();
    let y = px(h) / 2;
    let mut widths = Vec::with_capacity(entries.len());
    for (_, text) in entries {
        widths.push(text_width(area, text, &style)?);
    }
    let total: i32 = widths.iter().map(|tw| 24 + 6 + tw + 22).sum();
    let mut x = (px(w) - total - 10).max(5);
    for ((swatch, text), tw) in entries.iter().zip(widths) {
        match swatch {
            Swatch::Bar(c) => area.draw(&Rectangle::new([(x + 3, y - 7), (x + 21, y + 7)], c.filled()))?,
            Swatch::Line(c) => area.draw(&PathElement::new(vec![(x, y), (x + 24, y)], c.stroke_width(3)))?,
            Swatch::Dashed(c) => {
                for dx in [0, 9, 18] {
                    area.draw(&PathElement::new(vec![(x + dx, y), (x + dx + 5, y)], c.stroke_width(2)))?;
                }
            }
            Swatch::Marker(c) => {
                area.draw(&Circle::new((x + 12, y), 6, c.filled()))?;
                area.draw(&Circle::new((x + 12, y), 6, DARK.stroke_width(1)))?;
            }
            Swatch::Band(c) => area.draw(&Rectangle::new([(x + 2, y - 8), (x + 22, y + 8)], c.mix(0.3).filled()))?,
        }
        area.draw(&Text::new(text.to_string(), (x + 30, y), style.clone()))?;
        x += 24 + 6 + tw + 22;
    }
    Ok(())
}

/// A vertical colour bar beside a plot whose pixel rectangle is `plot`, drawn on the root.
fn colour_bar<DB: DrawingBackend>(
    root: &Area<DB>,
    plot: &(Range<i32>, Range<i32>),
    scale: Scale,
    label: &str,
) -> Drawn<DB> {
    let (x, y) = plot;
    let height = (y.end - y.start).max(20);
    let area = root.clone().shrink((x.end + 22, y.start), (24 + 95, height));
    let desc_width = text_width(root, label, &font(16.0))?;
    let desc_size = if desc_width > 0 && f64::from(desc_width) > 0.95 * f64::from(height) {
        (16.0 * 0.95 * f64::from(height) / f64::from(desc_width)).max(9.0)
    } else {
        16.0
    };
    let mut bar = ChartBuilder::on(&area)
        .right_y_label_area_size(95)
        .build_cartesian_2d(0.0..1.0, scale.lo..scale.hi)?;
    let span = scale.hi - scale.lo;
    let format = move |v: &f64| tick_label(*v, span);
    bar.configure_mesh()
        .disable_mesh()
        .x_labels(0)
        .y_labels(6)
        .y_label_formatter(&format)
        .y_desc(label)
        .set_all_tick_mark_size(6)
        .label_style(font(14.0))
        .axis_desc_style(font(desc_size))
        .draw()?;
    let steps = 128_u32;
    bar.draw_series((0..steps).map(|i| {
        let a = scale.lo + span * f64::from(i) / f64::from(steps);
        let b = scale.lo + span * f64::from(i + 1) / f64::from(steps);
        Rectangle::new(
            [(0.0, a), (1.0, b)],
            viridis((f64::from(i) + 0.5) / f64::from(steps)).filled(),
        )
    }))?;
    bar.draw_series(std::iter::once(Rectangle::new(
        [(0.0, scale.lo), (1.0, scale.hi)],
        DARK.stroke_width(1),
    )))?;
    Ok(())
}

/// Splits a label into lines no wider than `max_width` pixels (words are never split).
fn wrap<DB: DrawingBackend>(
    area: &Area<DB>,
    text: &str,
    style: &TextStyle,
    max_width: i32,
) -> Result<Vec<String>, DrawError<DB>> {
    let mut lines: Vec<String> = Vec::new();
    for word in text.split_whitespace() {
        let joined = lines.last().map(|line| format!("{line} {word}"));
        match joined {
            Some(candidate) if text_width(area, &candidate, style)? <= max_width => {
                if let Some(last) = lines.last_mut() {
                    *last = candidate;
                }
            }
            _ => lines.push(word.to_string()),
        }
    }
    Ok(lines)
}

// ----------------------------------------------------------------------------------------
// 1. Outcome bars.

struct BarsFigure {
    title: String,
    categories: Vec<String>,
    ours: Vec<Option<f64>>,
    paper: Vec<Option<f64>>,
    any_paper: bool,
    y: (f64, f64),
}

impl Figure for BarsFigure {
    fn draw<DB: DrawingBackend>(&self, root: &Area<DB>) -> Drawn<DB> {
        let body = titled(root, &self.title)?;
        let (legend_row, plot) = body.split_vertically(34);
        let mut entries = vec![(Swatch::Bar(BROOKS), "Brooks")];
        if self.any_paper {
            entries.push((Swatch::Bar(PAPER), "paper"));
        }
        legend(&legend_row, &entries)?;

        let n = self.categories.len();
        #[allow(clippy::cast_precision_loss)]
        let slots = n.max(1) as f64;
        let mut chart = ChartBuilder::on(&plot)
            .margin(15)
            .x_label_area_size(70)
            .y_label_area_size(80)
            .build_cartesian_2d(0.0..slots, self.y.0..self.y.1)?;
        let span = self.y.1 - self.y.0;
        let format = move |v: &f64| tick_label(*v, span);
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(0)
            .y_labels(8)
            .y_label_formatter(&format)
            .y_desc("episodes (%)")
            .label_style(font(16.0))
            .axis_desc_style(font(18.0))
            .bold_line_style(GRID)
            .light_line_style(WHITE)
            .draw()?;
        let plot_px = chart.plotting_area().get_pixel_range();
        if n == 0 {
            return no_data(root, plot_px);
        }
        if self.y.0 < 0.0 {
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(0.0, 0.0), (slots, 0.0)],
                DARK.stroke_width(1),
            )))?;
        }

        let width = if self.any_paper { 0.36 } else { 0.5 };
        let ours_left = if self.any_paper { 0.5 - 0.01 - width } else { 0.25 };
        let paper_left = 0.51;
        let value_style = anchored(14.0, HPos::Center, VPos::Bottom);
        let mut bars = Vec::new();
        for i in 0..n {
            #[allow(clippy::cast_precision_loss)]
            let i0 = i as f64;
            bars.push((i0 + ours_left, self.ours[i], BROOKS));
            if let Some(p) = self.paper[i] {
                bars.push((i0 + paper_left, Some(p), PAPER));
            }
        }
        for &(left, value, colour) in &bars {
            let centre = left + width / 2.0;
            let Some(v) = value else {
                let at = chart.backend_coord(&(centre, 0.0_f64.max(self.y.0)));
                root.draw(&Text::new("n/a", (at.0, at.1 - 3), value_style.clone().color(&GREY)))?;
                continue;
            };
            chart.draw_series(std::iter::once(Rectangle::new(
                [(left, 0.0), (left + width, v)],
                colour.filled(),
            )))?;
            let label = if v.abs() >= 10.0 || v == 0.0 {
                format!("{v:.0}%")
            } else {
                format!("{v:.1}%")
            };
            let bar_px = chart.backend_coord(&(left + width, 0.0)).0 - chart.backend_coord(&(left, 0.0)).0;
            if text_width(root, &label, &value_style)? <= bar_px + 8 {
                // Above a bar, or below a negative one.
                let at = chart.backend_coord(&(centre, v));
                let (dy, style) = if v >= 0.0 {
                    (-3, value_style.clone())
                } else {
                    (3, anchored(14.0, HPos::Center, VPos::Top))
                };
                root.draw(&Text::new(label, (at.0, at.1 + dy), style))?;
            }
        }

        // Category names under the axis, wrapped to their slot.
        let label_style = anchored(16.0, HPos::Center, VPos::Top);
        let slot_px = (plot_px.0.end - plot_px.0.start) / px(u32::try_from(n).unwrap_or(u32::MAX)).max(1);
        for (i, name) in self.categories.iter().enumerate() {
            #[allow(clippy::cast_precision_loss)]
            let centre = chart.backend_coord(&(i as f64 + 0.5, self.y.0)).0;
            let mut lines = wrap(root, name, &label_style, (slot_px - 8).max(20))?;
            if lines.len() > 3 {
                lines.truncate(3);
                if let Some(last) = lines.last_mut() {
                    last.push('…');
                }
            }
            for (row, line) in (0_i32..).zip(lines) {
                root.draw(&Text::new(
                    line,
                    (centre, plot_px.1.end + 10 + row * 19),
                    label_style.clone(),
                ))?;
            }
        }
        Ok(())
    }
}

// ----------------------------------------------------------------------------------------
// 2. Heat map.

struct HeatFigure<'a> {
    map: &'a HeatMap,
    x: (f64, f64),
    y: (f64, f64),
    scale: Scale,
    has_data: bool,
}

/// Horizontal runs of equally coloured cells of one row: (x0, x1, colour).
fn row_runs(row: &[Option<f64>], x0: f64, cell: f64, scale: Scale) -> Vec<(f64, f64, RGBColor)> {
    let mut runs: Vec<(f64, f64, RGBColor)> = Vec::new();
    for (i, value) in row.iter().enumerate() {
        #[allow(clippy::cast_precision_loss)]
        let left = x0 + i as f64 * cell;
        let Some(colour) = value.and_then(|v| scale.colour(v)) else {
            continue;
        };
        match runs.last_mut() {
            Some(last) if last.2 == colour && (last.1 - left).abs() < 1e-9 * cell.max(1.0) => last.1 = left + cell,
            _ => runs.push((left, left + cell, colour)),
        }
    }
    runs
}

impl Figure for HeatFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &Area<DB>) -> Drawn<DB> {
        const COLOUR_BAR: i32 = 150;
        const Y_LABELS: i32 = 70;
        const X_LABELS: i32 = 55;
        const MARGIN: i32 = 15;
        let map = self.map;
        let body = titled(root, &map.title)?;
        let (bw, bh) = body.dim_in_pixel();
        let (bw, bh) = (px(bw), px(bh));
        let room_w = f64::from((bw - COLOUR_BAR - Y_LABELS - 2 * MARGIN).max(40));
        let room_h = f64::from((bh - X_LABELS - 2 * MARGIN).max(40));
        let (xspan, yspan) = (self.x.1 - self.x.0, self.y.1 - self.y.0);
        let per_metre = (room_w / xspan).min(room_h / yspan);
        // Equal aspect: the plot is exactly xspan × yspan metres at `per_metre` px/m.
        #[allow(clippy::cast_possible_truncation)]
        let plot_w = ((xspan * per_metre).round() as i32).clamp(10, 10_000);
        #[allow(clippy::cast_possible_truncation)]
        let plot_h = ((yspan * per_metre).round() as i32).clamp(10, 10_000);
        let chart_w = plot_w + Y_LABELS + 2 * MARGIN;
        let chart_h = plot_h + X_LABELS + 2 * MARGIN;
        let left = ((bw - COLOUR_BAR - chart_w) / 2).max(0);
        let top = ((bh - chart_h) / 2).max(0);
        let area = body.clone().shrink((left, top), (chart_w, chart_h));
        let mut chart = ChartBuilder::on(&area)
            .margin(MARGIN)
            .x_label_area_size(X_LABELS)
            .y_label_area_size(Y_LABELS)
            .build_cartesian_2d(self.x.0..self.x.1, self.y.0..self.y.1)?;
        let format_x = move |v: &f64| tick_label(*v, xspan);
        let format_y = move |v: &f64| tick_label(*v, yspan);
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels(8)
            .y_labels(8)
            .x_label_formatter(&format_x)
            .y_label_formatter(&format_y)
            .x_desc("x (m)")
            .y_desc("y (m)")
            .label_style(font(15.0))
            .axis_desc_style(font(17.0))
            .draw()?;
        let plot_px = chart.plotting_area().get_pixel_range();

        // Cells, clipped to the map, merged into runs of equal colour.
        let cell = map.cell_m;
        let (x0, x1, y0, y1) = (self.x.0, self.x.1, self.y.0, self.y.1);
        let origin_x = map.x_range_m.0.min(map.x_range_m.1);
        let origin_x = if plottable(origin_x) { origin_x } else { x0 };
        let origin_y = map.y_range_m.0.min(map.y_range_m.1);
        let origin_y = if plottable(origin_y) { origin_y } else { y0 };
        let mut cells = Vec::new();
        for (j, row) in map.values.iter().enumerate() {
            #[allow(clippy::cast_precision_loss)]
            let bottom = origin_y + j as f64 * cell;
            let (b, t) = (bottom.max(y0), (bottom + cell).min(y1));
            if b >= t {
                continue;
            }
            for (l, r, colour) in row_runs(row, origin_x, cell, self.scale) {
                let (l, r) = (l.max(x0), r.min(x1));
                if l < r {
                    cells.push(Rectangle::new([(l, b), (r, t)], colour.filled()));
                }
            }
        }
        chart.draw_series(cells)?;
        chart.draw_series(std::iter::once(Rectangle::new(
            [(x0, y0), (x1, y1)],
            DARK.stroke_width(1),
        )))?;
        if !self.has_data {
            no_data(root, plot_px.clone())?;
        }

        let inside =
            |&(x, y): &(f64, f64)| plottable(x) && plottable(y) && (x0..=x1).contains(&x) && (y0..=y1).contains(&y);
        chart.draw_series(
            map.plants
                .iter()
                .filter(|p| inside(p))
                .map(|&p| Circle::new(p, 3, DARK.filled())),
        )?;

        let label_style = anchored(15.0, HPos::Left, VPos::Center);
        for (k, (x, y, name)) in map.marks.iter().enumerate() {
            if !inside(&(*x, *y)) {
                continue;
            }
            let colour = MARK_COLOURS[k % MARK_COLOURS.len()];
            chart.draw_series([
                Circle::new((*x, *y), 7, colour.filled()),
                Circle::new((*x, *y), 7, DARK.stroke_width(2)),
            ])?;
            if name.trim().is_empty() {
                continue;
            }
            let at = chart.backend_coord(&(*x, *y));
            let (tw, th) = root.estimate_text_size(name, &label_style)?;
            let (tw, th) = (px(tw), px(th));
            // Right of the point, or left of it near the right edge.
            let start = if at.0 + 13 + tw > plot_px.0.end {
                at.0 - 14 - tw
            } else {
                at.0 + 13
            };
            root.draw(&Rectangle::new(
                [(start - 3, at.1 - th / 2 - 3), (start + tw + 3, at.1 + th / 2 + 3)],
                WHITE.mix(0.8).filled(),
            ))?;
            root.draw(&Text::new(name.clone(), (start, at.1), label_style.clone()))?;
        }

        colour_bar(root, &plot_px, self.scale, &map.colour_label)
    }
}

// ----------------------------------------------------------------------------------------
// 3. Episode.

/// At most this many image columns (more steps are max-pooled into columns).
const MAX_COLUMNS: usize = 600;

/// One image column: steps [x0, x1) in plot coordinates and its bins.
struct Column {
    x0: f64,
    x1: f64,
    bins: Vec<Option<f64>>,
}

fn image_columns(envelopes: &[Vec<f64>], steps: usize, bins: usize) -> Vec<Column> {
    if steps == 0 || bins == 0 {
        return Vec::new();
    }
    let per_column = steps.div_ceil(MAX_COLUMNS).max(1);
    (0..steps.div_ceil(per_column))
        .map(|c| {
            let (s0, s1) = (c * per_column, ((c + 1) * per_column).min(steps));
            let bins = (0..bins)
                .map(|b| {
                    (s0..s1)
                        .filter_map(|s| envelopes.get(s).and_then(|e| e.get(b)).copied())
                        .filter(|v| plottable(*v))
                        .reduce(f64::max)
                })
                .collect();
            #[allow(clippy::cast_precision_loss)]
            let (x0, x1) = (s0 as f64 - 0.5, s1 as f64 - 0.5);
            Column { x0, x1, bins }
        })
        .collect()
}

struct EpisodeDrawing {
    title: String,
    steps: usize,
    bins: usize,
    left: Vec<Column>,
    right: Vec<Column>,
    scale: Scale,
    q: Vec<Option<f64>>,
    q_range: (f64, f64),
    loops: Vec<String>,
    driver: Vec<Option<usize>>,
}

/// Width kept free at the right of every panel (colour bar), so the step axes line up.
const PANEL_RIGHT: u32 = 150;
const PANEL_Y_LABELS: u32 = 80;

impl EpisodeDrawing {
    fn step_range(&self) -> (f64, f64) {
        #[allow(clippy::cast_precision_loss)]
        let n = self.steps.max(1) as f64;
        (-0.5, n - 0.5)
    }

    fn image_panel<DB: DrawingBackend>(
        &self,
        root: &Area<DB>,
        panel: &Area<DB>,
        name: &str,
        columns: &[Column],
    ) -> Drawn<DB> {
        let (w, _) = panel.dim_in_pixel();
        let (area, _) = panel.split_horizontally(w.saturating_sub(PANEL_RIGHT));
        let (s0, s1) = self.step_range();
        #[allow(clippy::cast_precision_loss)]
        let reach = if self.bins == 0 { 50.0 } else { self.bins as f64 } * ENVELOPE_BIN_M;
        let mut chart = ChartBuilder::on(&area)
            .margin(10)
            .caption(name, font(18.0))
            .x_label_area_size(35)
            .y_label_area_size(PANEL_Y_LABELS)
            .build_cartesian_2d(s0..s1, 0.0..reach)?;
        let format_y = move |v: &f64| tick_label(*v, reach);
        let format_x = |v: &f64| integer_label(*v);
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels(10)
            .y_labels(8)
            .x_label_formatter(&format_x)
            .y_label_formatter(&format_y)
            .y_desc("distance (m)")
            .label_style(font(15.0))
            .axis_desc_style(font(17.0))
            .draw()?;
        let mut cells = Vec::new();
        for column in columns {
            // Vertical runs of equal colour.
            let mut run: Option<(usize, RGBColor)> = None;
            for b in 0..=column.bins.len() {
                let colour = column.bins.get(b).copied().flatten().and_then(|v| self.scale.colour(v));
                if let Some((start, c)) = run {
                    if colour != Some(c) {
                        #[allow(clippy::cast_precision_loss)]
                        let (y0, y1) = (start as f64 * ENVELOPE_BIN_M, b as f64 * ENVELOPE_BIN_M);
                        cells.push(Rectangle::new([(column.x0, y0), (column.x1, y1)], c.filled()));
                        run = None;
                    }
                }
                if run.is_none() {
                    run = colour.map(|c| (b, c));
                }
            }
        }
        chart.draw_series(cells)?;
        chart.draw_series(std::iter::once(Rectangle::new(
            [(s0, 0.0), (s1, reach)],
            DARK.stroke_width(1),
        )))?;
        let plot_px = chart.plotting_area().get_pixel_range();
        if columns.iter().all(|c| c.bins.iter().all(Option::is_none)) {
            no_data(root, plot_px.clone())?;
        }
        colour_bar(root, &plot_px, self.scale, "intensity")
    }

    fn q_panel<DB: DrawingBackend>(&self, root: &Area<DB>, panel: &Area<DB>) -> Drawn<DB> {
        let (legend_row, rest) = panel.split_vertically(34);
        let driving: Vec<(usize, String)> = self
            .loops
            .iter()
            .enumerate()
            .skip(1)
            .map(|(i, name)| (i, format!("{name} loop drove")))
            .collect();
        let mut entries = vec![(Swatch::Line(BROOKS), "Q_approach − Q_avoid")];
        entries.extend(
            driving
                .iter()
                .filter_map(|(i, label)| Some((Swatch::Band(loop_shade(*i)?), label.as_str()))),
        );
        entries.push((Swatch::Dashed(GREY), "±0.5"));
        legend(&legend_row, &entries)?;
        let (w, _) = rest.dim_in_pixel();
        let (area, _) = rest.split_horizontally(w.saturating_sub(PANEL_RIGHT));
        let (s0, s1) = self.step_range();
        let (q0, q1) = self.q_range;
        let mut chart = ChartBuilder::on(&area)
            .margin(10)
            .x_label_area_size(50)
            .y_label_area_size(PANEL_Y_LABELS)
            .build_cartesian_2d(s0..s1, q0..q1)?;
        let span = q1 - q0;
        let format_y = move |v: &f64| tick_label(*v, span);
        let format_x = |v: &f64| integer_label(*v);
        chart
            .configure_mesh()
            .disable_x_mesh()
            .bold_line_style(GRID)
            .light_line_style(WHITE)
            .x_labels(10)
            .y_labels(8)
            .x_label_formatter(&format_x)
            .y_label_formatter(&format_y)
            .x_desc("step")
            .y_desc("Q_ap − Q_av")
            .label_style(font(15.0))
            .axis_desc_style(font(17.0))
            .draw()?;

        // Shade the runs of steps each loop but the first drove, in its colour.
        let mut bands = Vec::new();
        let mut run: Option<(usize, usize)> = None; // (first step, loop)
        for s in 0..=self.driver.len() {
            let driving = self.driver.get(s).copied().flatten();
            if let Some((first, l)) = run {
                if driving != Some(l) {
                    if let Some(shade) = loop_shade(l) {
                        #[allow(clippy::cast_precision_loss)]
                        let (a, b) = (first as f64 - 0.5, s as f64 - 0.5);
                        bands.push(Rectangle::new([(a, q0), (b, q1)], shade.mix(0.3).filled()));
                    }
                    run = None;
                }
            }
            if run.is_none() {
                run = driving.map(|l| (s, l));
            }
        }
        chart.draw_series(bands)?;
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(s0, 0.0), (s1, 0.0)],
            DARK.stroke_width(1),
        )))?;
        for level in [-0.5, 0.5] {
            chart.draw_series(DashedLineSeries::new(
                vec![(s0, level), (s1, level)],
                6,
                5,
                GREY.stroke_width(1),
            ))?;
        }

        // The line, broken where Q is missing; isolated values as dots.
        let mut segments: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
        for (s, value) in self.q.iter().enumerate() {
            #[allow(clippy::cast_precision_loss)]
            let x = s as f64;
            match (value, segments.last_mut()) {
                (Some(v), Some(segment)) => segment.push((x, *v)),
                (None, Some(segment)) if !segment.is_empty() => segments.push(Vec::new()),
                _ => {}
            }
        }
        for segment in segments.into_iter().filter(|s| !s.is_empty()) {
            if segment.len() == 1 || self.steps <= 60 {
                chart.draw_series(segment.iter().map(|&p| Circle::new(p, 3, BROOKS.filled())))?;
            }
            if segment.len() > 1 {
                chart.draw_series(std::iter::once(PathElement::new(segment, BROOKS.stroke_width(2))))?;
            }
        }
        chart.draw_series(std::iter::once(Rectangle::new(
            [(s0, q0), (s1, q1)],
            DARK.stroke_width(1),
        )))?;
        if self.q.iter().all(Option::is_none) && !self.driver.iter().flatten().any(|&l| l > 0) {
            no_data(root, chart.plotting_area().get_pixel_range())?;
        }
        Ok(())
    }
}

impl Figure for EpisodeDrawing {
    fn draw<DB: DrawingBackend>(&self, root: &Area<DB>) -> Drawn<DB> {
        let body = titled(root, &self.title)?;
        let (_, h) = body.dim_in_pixel();
        let image_h = h * 9 / 25;
        let (top, rest) = body.split_vertically(image_h);
        let (middle, bottom) = rest.split_vertically(image_h);
        self.image_panel(root, &top, "left ear", &self.left)?;
        self.image_panel(root, &middle, "right ear", &self.right)?;
        self.q_panel(root, &bottom)
    }
}

// ----------------------------------------------------------------------------------------
// 4. Learning curve.

struct CurveFigure {
    title: String,
    ours: Vec<(f64, f64)>,
    paper: Vec<(f64, f64)>,
    phases: Vec<(f64, String)>,
    x: (f64, f64),
    y: (f64, f64),
    has_data: bool,
}

impl Figure for CurveFigure {
    fn draw<DB: DrawingBackend>(&self, root: &Area<DB>) -> Drawn<DB> {
        const ROW: i32 = 20;
        let body = titled(root, &self.title)?;
        let (legend_row, plot) = body.split_vertically(34);
        let mut entries = vec![(Swatch::Line(BROOKS), "Brooks")];
        if !self.paper.is_empty() {
            entries.push((Swatch::Marker(PAPER), "paper"));
        }
        if !self.phases.is_empty() {
            entries.push((Swatch::Dashed(GREY), "phase start"));
        }
        legend(&legend_row, &entries)?;

        const MARGIN: i32 = 15;
        const Y_LABELS: i32 = 85;
        // Phase names go in rows above the plot: place them on the plot's pixel columns
        // (known before the chart is built: the margins and label area are fixed).
        let mut phases: Vec<&(f64, String)> = self.phases.iter().collect();
        phases.sort_by(|a, b| a.0.total_cmp(&b.0));
        let label_style = anchored(15.0, HPos::Left, VPos::Bottom);
        let (plot_w, _) = plot.dim_in_pixel();
        let (plot_x0, plot_x1) = (MARGIN + Y_LABELS, px(plot_w) - MARGIN);
        let (root_w, _) = root.dim_in_pixel();
        let mut placed = Vec::with_capacity(phases.len());
        let mut row_ends: Vec<i32> = Vec::new();
        for (x, name) in &phases {
            let t = (x - self.x.0) / (self.x.1 - self.x.0);
            #[allow(clippy::cast_possible_truncation)]
            let at = f64::from(plot_x0) + t * f64::from(plot_x1 - plot_x0);
            #[allow(clippy::cast_possible_truncation)]
            let at = at.round().clamp(0.0, 1e6) as i32;
            let tw = text_width(root, name, &label_style)?;
            let start = (at + 4).min(px(root_w) - tw - 5).max(2);
            let row = match row_ends.iter().position(|&end| end < start - 8) {
                Some(row) => row,
                None if row_ends.len() < 3 => {
                    row_ends.push(i32::MIN);
                    row_ends.len() - 1
                }
                None => row_ends
                    .iter()
                    .enumerate()
                    .min_by_key(|(_, &end)| end)
                    .map_or(0, |(i, _)| i),
            };
            if let Some(end) = row_ends.get_mut(row) {
                *end = start + tw;
            }
            placed.push((*x, name.clone(), tw, i32::try_from(row).unwrap_or(0)));
        }
        let rows = i32::try_from(row_ends.len()).unwrap_or(3);
        let mut chart = ChartBuilder::on(&plot)
            .margin(MARGIN)
            .margin_top(12 + rows * ROW)
            .x_label_area_size(55)
            .y_label_area_size(Y_LABELS)
            .build_cartesian_2d(self.x.0..self.x.1, self.y.0..self.y.1)?;
        let yspan = self.y.1 - self.y.0;
        // Iterations are whole numbers.
        let format_x = |v: &f64| integer_label(*v);
        let format_y = move |v: &f64| tick_label(*v, yspan);
        chart
            .configure_mesh()
            .bold_line_style(GRID)
            .light_line_style(WHITE)
            .x_labels(8)
            .y_labels(8)
            .x_label_formatter(&format_x)
            .y_label_formatter(&format_y)
            .x_desc("iteration")
            .y_desc("average return")
            .label_style(font(16.0))
            .axis_desc_style(font(18.0))
            .draw()?;
        let plot_px = chart.plotting_area().get_pixel_range();

        // Phase starts: dashed lines, names in their rows above the plot.
        for (x, name, tw, row) in placed {
            chart.draw_series(DashedLineSeries::new(
                vec![(x, self.y.0), (x, self.y.1)],
                7,
                5,
                GREY.stroke_width(2),
            ))?;
            let at = chart.backend_coord(&(x, self.y.1)).0;
            let start = (at + 4).min(px(root_w) - tw - 5).max(2);
            let baseline = plot_px.1.start - 3 - row * ROW;
            root.draw(&PathElement::new(
                vec![(at, plot_px.1.start), (at, baseline - 2)],
                GREY.stroke_width(1),
            ))?;
            root.draw(&Text::new(name, (start, baseline), label_style.clone()))?;
        }

        // Our curve, broken at non-finite returns.
        let mut segments: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
        for &(x, y) in &self.ours {
            match segments.last_mut() {
                Some(segment) if plottable(y) => segment.push((x, y)),
                Some(segment) if !segment.is_empty() => segments.push(Vec::new()),
                _ => {}
            }
        }
        let dots = self.ours.len() <= 40;
        for segment in segments.into_iter().filter(|s| !s.is_empty()) {
            if dots || segment.len() == 1 {
                chart.draw_series(segment.iter().map(|&p| Circle::new(p, 3, BROOKS.filled())))?;
            }
            if segment.len() > 1 {
                chart.draw_series(std::iter::once(PathElement::new(segment, BROOKS.stroke_width(2))))?;
            }
        }
        chart.draw_series(self.paper.iter().map(|&p| Circle::new(p, 6, PAPER.filled())))?;
        chart.draw_series(self.paper.iter().map(|&p| Circle::new(p, 6, DARK.stroke_width(1))))?;
        if !self.has_data {
            no_data(root, plot_px)?;
        }
        Ok(())
    }
}

// ----------------------------------------------------------------------------------------
// Paths in the plane and scatters, coloured by the loop that drove (the docking task's).

/// The colour of loop `index` where every loop has one (paths and scatters).
fn loop_colour(index: Option<usize>) -> RGBColor {
    const COLOURS: [RGBColor; 6] = [
        RGBColor(214, 39, 40),
        BROOKS,
        RGBColor(44, 160, 44),
        RGBColor(148, 103, 189),
        PAPER,
        RGBColor(23, 190, 207),
    ];
    index.map_or(GREY, |i| COLOURS[i % COLOURS.len()])
}

/// Episodes' paths in the plane (m), each step's segment coloured by the loop that drove it,
/// over the plants and flowers of the arena.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trajectories {
    pub title: String,
    pub loops: Vec<String>,
    /// Per episode, per step: (x m, y m, the loop that drove).
    pub paths: Vec<Vec<(f64, f64, Option<usize>)>>,
    pub plants: Vec<(f64, f64)>,
    /// (x m, y m, where the opening faces in degrees, if oriented).
    pub flowers: Vec<(f64, f64, Option<f64>)>,
}

/// Points coloured by the loop that drove, e.g. speed against range.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Scatter {
    pub title: String,
    pub x_desc: String,
    pub y_desc: String,
    pub loops: Vec<String>,
    pub points: Vec<(f64, f64, Option<usize>)>,
}

/// Writes the paths to `<stem>.png` and `<stem>.svg`, on equal axes.
pub fn trajectories(stem: &Path, t: &Trajectories) -> Result<Vec<PathBuf>, FigureError> {
    let xs = t
        .paths
        .iter()
        .flatten()
        .map(|p| p.0)
        .chain(t.plants.iter().map(|p| p.0));
    let ys = t
        .paths
        .iter()
        .flatten()
        .map(|p| p.1)
        .chain(t.plants.iter().map(|p| p.1));
    let xs = xs.chain(t.flowers.iter().map(|f| f.0));
    let ys = ys.chain(t.flowers.iter().map(|f| f.1));
    let (x, y) = (bounds(xs).unwrap_or((-1.0, 1.0)), bounds(ys).unwrap_or((-1.0, 1.0)));
    // Equal scales: the longer side decides, the other is centred.
    let half = 0.5 * (x.1 - x.0).max(y.1 - y.0).max(1.0) + 0.3;
    let (cx, cy) = (0.5 * (x.0 + x.1), 0.5 * (y.0 + y.1));
    render(
        stem,
        (800, 860),
        &PathsFigure {
            data: t.clone(),
            x: (cx - half, cx + half),
            y: (cy - half, cy + half),
        },
    )
}

/// Writes the scatter to `<stem>.png` and `<stem>.svg`.
pub fn scatter(stem: &Path, s: &Scatter) -> Result<Vec<PathBuf>, FigureError> {
    let finite: Vec<_> = s
        .points
        .iter()
        .filter(|p| plottable(p.0) && plottable(p.1))
        .copied()
        .collect();
    let x = padded(usable_bounds(finite.iter().map(|p| p.0)), 0.03, 0.03);
    let y = padded(usable_bounds(finite.iter().map(|p| p.1)), 0.03, 0.08);
    render(
        stem,
        FIGURE_SIZE,
        &ScatterFigure {
            data: Scatter {
                points: finite,
                ..s.clone()
            },
            x,
            y,
        },
    )
}

fn usable_bounds(values: impl IntoIterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = bounds(values).unwrap_or((0.0, 1.0));
    usable(lo.min(0.0), hi)
}

/// The loops' legend entries.
fn loop_entries(loops: &[String]) -> Vec<(Swatch, &str)> {
    loops
        .iter()
        .enumerate()
        .map(|(i, name)| (Swatch::Line(loop_colour(Some(i))), name.as_str()))
        .collect()
}

type Plane<'a, DB> =
    ChartContext<'a, DB, Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>>;

/// A chart of `plot` over `x` × `y` with the mesh the paths and scatters share: grid lines,
/// ticks to the span's precision, and the axes' names.
fn meshed_chart<'a, DB: DrawingBackend>(
    plot: &'a Area<DB>,
    x: (f64, f64),
    y: (f64, f64),
    (x_desc, y_desc): (&str, &str),
) -> Result<Plane<'a, DB>, DrawError<DB>> {
    let mut chart = ChartBuilder::on(plot)
        .margin(15)
        .x_label_area_size(55)
        .y_label_area_size(75)
        .build_cartesian_2d(x.0..x.1, y.0..y.1)?;
    let (xs, ys) = (x.1 - x.0, y.1 - y.0);
    let fx = move |v: &f64| tick_label(*v, xs);
    let fy = move |v: &f64| tick_label(*v, ys);
    chart
        .configure_mesh()
        .bold_line_style(GRID)
        .light_line_style(WHITE)
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style(font(16.0))
        .axis_desc_style(font(18.0))
        .draw()?;
    Ok(chart)
}

struct PathsFigure {
    data: Trajectories,
    x: (f64, f64),
    y: (f64, f64),
}

impl Figure for PathsFigure {
    fn draw<DB: DrawingBackend>(&self, root: &Area<DB>) -> Drawn<DB> {
        let body = titled(root, &self.data.title)?;
        let (legend_row, plot) = body.split_vertically(34);
        let mut entries = loop_entries(&self.data.loops);
        entries.push((Swatch::Marker(RGBColor(60, 120, 60)), "plant"));
        entries.push((Swatch::Marker(RGBColor(227, 119, 194)), "flower"));
        legend(&legend_row, &entries)?;
        let mut chart = meshed_chart(&plot, self.x, self.y, ("x (m)", "y (m)"))?;
        chart.draw_series(
            self.data
                .plants
                .iter()
                .map(|&(x, y)| Circle::new((x, y), 5, RGBColor(60, 120, 60).filled())),
        )?;
        for path in &self.data.paths {
            for pair in path.windows(2) {
                let (a, b) = (pair[0], pair[1]);
                if [a.0, a.1, b.0, b.1].iter().all(|v| plottable(*v)) {
                    chart.draw_series(std::iter::once(PathElement::new(
                        vec![(a.0, a.1), (b.0, b.1)],
                        loop_colour(b.2).stroke_width(2),
                    )))?;
                }
            }
        }
        let flower = RGBColor(227, 119, 194);
        for &(x, y, facing) in &self.data.flowers {
            chart.draw_series(std::iter::once(Circle::new((x, y), 7, flower.filled())))?;
            if let Some(deg) = facing.filter(|d| plottable(*d)) {
                let (dx, dy) = (0.35 * deg.to_radians().cos(), 0.35 * deg.to_radians().sin());
                chart.draw_series(std::iter::once(PathElement::new(
                    vec![(x, y), (x + dx, y + dy)],
                    flower.stroke_width(3),
                )))?;
            }
        }
        if self.data.paths.iter().all(Vec::is_empty) {
            let range = chart.plotting_area().get_pixel_range();
            no_data(root, range)?;
        }
        Ok(())
    }
}

struct ScatterFigure {
    data: Scatter,
    x: (f64, f64),
    y: (f64, f64),
}

impl Figure for ScatterFigure {
    fn draw<DB: DrawingBackend>(&self, root: &Area<DB>) -> Drawn<DB> {
        let body = titled(root, &self.data.title)?;
        let (legend_row, plot) = body.split_vertically(34);
        legend(&legend_row, &loop_entries(&self.data.loops))?;
        let descs = (self.data.x_desc.as_str(), self.data.y_desc.as_str());
        let mut chart = meshed_chart(&plot, self.x, self.y, descs)?;
        chart.draw_series(
            self.data
                .points
                .iter()
                .map(|&(x, y, l)| Circle::new((x, y), 2, loop_colour(l).filled())),
        )?;
        if self.data.points.is_empty() {
            let range = chart.plotting_area().get_pixel_range();
            no_data(root, range)?;
        }
        Ok(())
    }
}
