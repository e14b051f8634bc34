//! Object classes by name: what an object of a class sounds like, how big it is, and how a
//! recording of it at one distance becomes its echo at another. EchoVR knows no class of its
//! own besides the background; the reference bat's pole and plant are registered by
//! `brooks-bat` ([`reference`] holds them), and a user's crate registers its own (a flower)
//! without editing this crate.
//!
//! A class brings:
//! - its **recordings' grid**: the reference distances it was recorded at and, for an object
//!   that sounds different from different sides, the aspect angles;
//! - its **synthesis rule** ([`EchoWindows`]): the reference distance chosen for an object
//!   at range r, and the windows cut from that recording and where they land (§1.4);
//! - its **echo model** for the procedural bank ([`ProceduralObject`]): the reflections one
//!   microphone receives;
//! - its **size**: the contact radius of the contact test (§5.5) and the body radius that
//!   keeps objects from standing inside one another.

pub mod reference;

use crate::echo_bank::procedural::Scene;
use crate::synthesis::shift::Placement;
use crate::synthesis::windows::Window;
use crate::waveform::SAMPLES;
use brooks::registry::RegistryError;
use std::fmt;
use std::sync::Arc;

/// A class's index in its registry. Index 0 is always the background.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ClassId(pub u16);

impl ClassId {
    /// No object: the emission leak, room and noise.
    pub const BACKGROUND: Self = Self(0);

    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// One window of a reference recording, pasted into the synthesised echo: samples
/// `[from, from + len)` of the recording, moved and attenuated as `placement` says.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Piece {
    pub from: usize,
    pub len: usize,
    pub placement: Placement,
}

/// How a class's recordings become echoes (§1.4): the rule of the reference code for the pole
/// and the plant ([`reference`]), a table of windows ([`WindowTable`]) for a new class, or
/// any rule of a user's.
///
/// A class recorded every 0.5 m: take the nearest recording and move its echo's 0.4 m window:
///
/// ```
/// use brooks_worlds::classes::{EchoWindows, Piece};
/// use brooks_worlds::synthesis::shift::Placement;
/// use brooks_worlds::synthesis::windows::Window;
///
/// /// Recordings at 0.5, 1.0, …, 2.5 m; the echo lies from 0.1 m before to 0.3 m after the object.
/// struct Nearest;
///
/// impl EchoWindows for Nearest {
///     fn reference_distance(&self, r: f64) -> f64 {
///         ((r / 0.5).round() * 0.5).clamp(0.5, 2.5)
///     }
///     fn pieces(&self, r_ref: f64, r: f64, out: &mut Vec<Piece>) {
///         out.clear();
///         for w in self.echo_windows(r_ref) {
///             let (from, end) = w.samples();
///             let placement = Placement::shift(w.start_m, r_ref, r, 1.0);
///             out.push(Piece { from, len: end - from, placement });
///         }
///     }
///     fn echo_windows(&self, r_ref: f64) -> Vec<Window> {
///         vec![Window { start_m: r_ref - 0.1, end_m: r_ref + 0.3 }]
///     }
/// }
///
/// let r_ref = Nearest.reference_distance(1.3);
/// assert_eq!(r_ref, 1.5);
/// let mut pieces = Vec::new();
/// Nearest.pieces(r_ref, 1.3, &mut pieces);
/// let Piece { from, len, placement } = pieces[0];
/// // Pasted 0.2 m earlier, and louder: 0.4 m less of two-way absorption.
/// assert!(placement.to < from && placement.gain > 1.0);
/// // The bank caches only what the pieces may cut (the default `span`).
/// let (start, end) = Nearest.span(r_ref);
/// assert!(start <= from && from + len <= end);
/// ```
pub trait EchoWindows: Send + Sync {
    /// The reference distance of an object at `r` m: one of the class's recording distances.
    fn reference_distance(&self, r: f64) -> f64;
    /// The pieces cut from the recording at `r_ref` for an object at `r` (cleared first).
    fn pieces(&self, r_ref: f64, r: f64, out: &mut Vec<Piece>);
    /// Where the object's own echo lies in a recording at `r_ref` (what the measured bank
    /// moves, and replaces by noise to make a background).
    fn echo_windows(&self, r_ref: f64) -> Vec<Window>;
    /// The samples of a recording at `r_ref` that synthesis may read (the bank caches only
    /// these): the union of every window [`EchoWindows::pieces`] can cut from it.
    fn span(&self, r_ref: f64) -> (usize, usize) {
        let windows = self.echo_windows(r_ref);
        let start = windows.iter().map(|w| w.samples().0).min().unwrap_or(0);
        let end = windows.iter().map(|w| w.samples().1).max().unwrap_or(0);
        (start, end.max(start))
    }
}

/// A class's echo model for the procedural bank: the reflections of the object of a cell
/// that reach one microphone in one repeat, pushed into the [`Scene`], which renders them
/// with the emission leak, room clutter, noise, spreading, absorption, the floor path and
/// the ears' directivity that every class shares.
///
/// A bush: one broad reflector at the cell's range and azimuth, heard well above the background:
///
/// ```
/// use brooks_worlds::classes::{ClassId, ClassRegistry, ObjectClass, ProceduralObject, WindowTable};
/// use brooks_worlds::echo_bank::procedural::{ProceduralConfig, ProceduralSource, Scene};
/// use brooks_worlds::echo_bank::CellId;
/// use brooks_worlds::waveform::sample_at_range;
/// use std::sync::Arc;
///
/// struct Bush;
///
/// impl ProceduralObject for Bush {
///     fn reflections(&self, scene: &mut Scene<'_>) {
///         let ((x, y), _) = scene.axes(); // towards the object, in the head's frame
///         let d = scene.distance_m();
///         let rho_m = scene.range_of(d * x, d * y, 0.0); // one-way range to this ear
///         let azimuth_deg = scene.azimuth_deg();
///         scene.reflect(rho_m, 30.0, 1.5, 0.0, azimuth_deg, 0.0); // strength at 1 m, ρ^−1.5
///     }
/// }
///
/// # fn main() -> Result<(), Box<dyn std::error::Error>> {
/// let mut classes = ClassRegistry::new();
/// let bush = classes.register(ObjectClass {
///     name: "bush".into(),
///     folder: "bush".into(),
///     aliases: Vec::new(),
///     contact_radius_m: 0.3,
///     body_radius_m: 0.3,
///     distances_m: vec![1.0],
///     aspects_deg: vec![0],
///     windows: Arc::new(WindowTable { windows: Vec::new() }),
///     model: Arc::new(Bush),
///     look: None,
/// })?;
/// let source = ProceduralSource::new(ProceduralConfig::default());
/// let cell = CellId { class: bush, distance_m: 1.0, azimuth_deg: 0, aspect_deg: 0 };
/// let near_1_m = sample_at_range(0.85)..sample_at_range(1.25);
/// let energy = |class: ClassId| -> f64 {
///     let recording = source.recording(classes.class(class), cell, 0, true); // repeat 0, left ear
///     recording[near_1_m.clone()].iter().map(|v| v * v).sum()
/// };
/// assert!(energy(bush) > 10.0 * energy(ClassId::BACKGROUND));
/// # Ok(())
/// # }
/// ```
pub trait ProceduralObject: Send + Sync {
    fn reflections(&self, scene: &mut Scene<'_>);

    /// What this model's echoes depend on beyond the generator's settings (which the bank's
    /// key holds), as a stable string: say it, and banks of the class may be cached on disk
    /// between processes. `None` (the default): the model's echoes are built in every
    /// process, and banks are shared within a process only with this very model.
    fn cache_key(&self) -> Option<String> {
        None
    }
}

/// The background: no object, the whole recording read.
struct Background;

impl EchoWindows for Background {
    fn reference_distance(&self, _r: f64) -> f64 {
        0.0
    }
    fn pieces(&self, _r_ref: f64, _r: f64, out: &mut Vec<Piece>) {
        out.clear();
    }
    fn echo_windows(&self, _r_ref: f64) -> Vec<Window> {
        Vec::new()
    }
    fn span(&self, _r_ref: f64) -> (usize, usize) {
        (0, SAMPLES)
    }
}

impl ProceduralObject for Background {
    fn reflections(&self, _scene: &mut Scene<'_>) {}
    // No parameters of its own; its code is in this crate's source fingerprint.
    fn cache_key(&self) -> Option<String> {
        Some("background".into())
    }
}

/// A class as registered.
#[derive(Clone)]
pub struct ObjectClass {
    /// Its name in specs, arenas, traces and seeds (`pole`, `plant`, `flower`).
    pub name: String,
    /// Its folder in the authors' layout (`planter` for the plant), and the file prefix of
    /// measured recordings; other spellings it is known by in `aliases`.
    pub folder: String,
    pub aliases: Vec<String>,
    /// A body nearer than this to the object's centre touches it (§5.5), m.
    pub contact_radius_m: f64,
    /// The object's own size, m: no other object may stand within it.
    pub body_radius_m: f64,
    /// The distances it was recorded at, m, ascending.
    pub distances_m: Vec<f64>,
    /// The aspects it was recorded at, whole degrees: the bearing of the listener from the
    /// object's opening axis. `[0]` for an object that sounds alike from every side.
    pub aspects_deg: Vec<i32>,
    pub windows: Arc<dyn EchoWindows>,
    pub model: Arc<dyn ProceduralObject>,
    /// How a viewer draws it; `None`: a default by its role in the task (what may be
    /// touched in one colour, obstacles by class).
    pub look: Option<ClassLook>,
}

/// How a viewer draws objects of a class: a colour and a shape, declared with the class.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ClassLook {
    /// `#rrggbb`.
    pub colour: String,
    pub shape: Shape,
}

/// The outline a viewer draws an object with (its size is the class's contact radius).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Shape {
    #[default]
    Disc,
    Square,
    Diamond,
}

impl Shape {
    /// Its name in the viewer's page data.
    pub fn name(self) -> &'static str {
        match self {
            Shape::Disc => "disc",
            Shape::Square => "square",
            Shape::Diamond => "diamond",
        }
    }
}

impl ObjectClass {
    /// Whether it sounds different from different sides (objects of it need an orientation).
    pub fn is_oriented(&self) -> bool {
        self.aspects_deg.len() > 1
    }

    /// The recorded aspect nearest to `aspect_deg` (any angle; wrapped to (−180, 180]).
    pub fn nearest_aspect(&self, aspect_deg: f64) -> i32 {
        let wrapped = brooks::pose::wrap_signed(aspect_deg.to_radians()).to_degrees();
        let distance = |a: i32| {
            let d = (a as f64 - wrapped).abs() % 360.0;
            d.min(360.0 - d)
        };
        self.aspects_deg
            .iter()
            .copied()
            .min_by(|a, b| distance(*a).total_cmp(&distance(*b)))
            .unwrap_or(0)
    }

    /// Whether `name` names this class (its name, folder or an alias).
    pub fn is_called(&self, name: &str) -> bool {
        self.name == name || self.folder == name || self.aliases.iter().any(|a| a == name)
    }

    fn check(&self) -> Result<(), String> {
        let ascending = self.distances_m.windows(2).all(|w| w[0] < w[1]);
        if self.distances_m.is_empty() || !ascending || self.distances_m.iter().any(|d| !d.is_finite() || *d < 0.0) {
            return Err("its distances must be finite, ≥ 0 and ascending, at least one".into());
        }
        if self.aspects_deg.is_empty() {
            return Err("it needs at least one aspect (0 for an unoriented class)".into());
        }
        if let Some(look) = &self.look {
            let c = look.colour.as_bytes();
            if !(c.len() == 7 && c[0] == b'#' && c[1..].iter().all(u8::is_ascii_hexdigit)) {
                return Err(format!("its colour must be `#rrggbb`, got `{}`", look.colour));
            }
        }
        for (what, r) in [("contact", self.contact_radius_m), ("body", self.body_radius_m)] {
            if !(r.is_finite() && r >= 0.0) {
                return Err(format!("its {what} radius must be finite and ≥ 0, got {r}"));
            }
        }
        Ok(())
    }
}

impl fmt::Debug for ObjectClass {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("ObjectClass")
            .field("name", &self.name)
            .field("contact_radius_m", &self.contact_radius_m)
            .field("distances_m", &self.distances_m)
            .field("aspects_deg", &self.aspects_deg)
            .finish()
    }
}

/// The classes a world knows, by name; the background is always class 0.
#[derive(Clone, Debug)]
pub struct ClassRegistry {
    classes: Vec<ObjectClass>,
}

impl Default for ClassRegistry {
    fn default() -> Self {
        Self::new()
    }
}

impl ClassRegistry {
    /// A registry holding the background only.
    pub fn new() -> Self {
        Self {
            classes: vec![ObjectClass {
                name: "background".into(),
                folder: "background".into(),
                aliases: Vec::new(),
                contact_radius_m: 0.0,
                body_radius_m: 0.0,
                distances_m: vec![0.0],
                aspects_deg: vec![0],
                windows: Arc::new(Background),
                model: Arc::new(Background),
                look: None,
            }],
        }
    }

    /// Register a class; its name, folder and aliases must not name another class.
    pub fn register(&mut self, class: ObjectClass) -> Result<ClassId, RegistryError> {
        let names = std::iter::once(&class.name)
            .chain(std::iter::once(&class.folder))
            .chain(&class.aliases);
        for name in names {
            if self.id(name).is_some() {
                return Err(RegistryError::Duplicate {
                    kind: "object class",
                    name: name.clone(),
                });
            }
        }
        class.check().map_err(|reason| RegistryError::Rejected {
            kind: "object class",
            name: class.name.clone(),
            reason,
        })?;
        let id = ClassId(self.classes.len().min(u16::MAX as usize) as u16);
        self.classes.push(class);
        Ok(id)
    }

    /// The class called `name` (its name, folder or an alias).
    pub fn id(&self, name: &str) -> Option<ClassId> {
        self.classes
            .iter()
            .position(|c| c.is_called(name))
            .map(|i| ClassId(i as u16))
    }

    /// [`ClassRegistry::id`], or an error that lists the registered classes.
    pub fn resolve(&self, name: &str) -> Result<ClassId, RegistryError> {
        self.id(name).ok_or_else(|| RegistryError::Unknown {
            kind: "object class",
            name: name.to_string(),
            known: self.names().map(str::to_string).collect(),
        })
    }

    pub fn get(&self, id: ClassId) -> Option<&ObjectClass> {
        self.classes.get(id.index())
    }

    /// The class of an id this registry gave out (the background for any other).
    pub fn class(&self, id: ClassId) -> &ObjectClass {
        self.classes.get(id.index()).unwrap_or(&self.classes[0])
    }

    /// Every class, the background first, with its id.
    pub fn iter(&self) -> impl Iterator<Item = (ClassId, &ObjectClass)> {
        self.classes.iter().enumerate().map(|(i, c)| (ClassId(i as u16), c))
    }

    /// The names of the object classes (the background excluded).
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.classes.iter().skip(1).map(|c| c.name.as_str())
    }

    pub fn len(&self) -> usize {
        self.classes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.classes.len() <= 1
    }
}

/// The simplest synthesis rule, for a new class: one window per recording distance, moved
/// by the §1.4 shift (absorption and spreading), and the reference distance "closest but
/// smaller" (the nearest recording below r, the first one below it).
#[derive(Clone, Debug, PartialEq)]
pub struct WindowTable {
    /// (recording distance, window) in ascending distance.
    pub windows: Vec<(f64, Window)>,
}

impl WindowTable {
    fn window(&self, r_ref: f64) -> Option<Window> {
        self.windows
            .iter()
            .find(|(d, _)| (d - r_ref).abs() < 1e-9)
            .map(|(_, w)| *w)
    }
}

impl EchoWindows for WindowTable {
    fn reference_distance(&self, r: f64) -> f64 {
        let below = self.windows.iter().rev().find(|(d, _)| *d <= r);
        below.or(self.windows.first()).map_or(0.0, |(d, _)| *d)
    }

    fn pieces(&self, r_ref: f64, r: f64, out: &mut Vec<Piece>) {
        out.clear();
        if let Some(w) = self.window(r_ref) {
            let (s, e) = w.samples();
            out.push(Piece {
                from: s,
                len: e.saturating_sub(s),
                placement: Placement::shift(w.start_m, r_ref, r, 1.0),
            });
        }
    }

    fn echo_windows(&self, r_ref: f64) -> Vec<Window> {
        self.window(r_ref).into_iter().collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classes_are_found_by_name_folder_and_alias_and_unknown_names_list_the_known() {
        let mut r = ClassRegistry::new();
        let plant = r.register(reference::plant()).unwrap();
        let pole = r.register(reference::pole()).unwrap();
        assert_eq!(r.id("planter"), Some(plant));
        assert_eq!(r.id("plant"), Some(plant));
        assert_eq!(r.id("pole"), Some(pole));
        assert_eq!(r.id("background"), Some(ClassId::BACKGROUND));
        let err = r.resolve("flower").unwrap_err().to_string();
        assert_eq!(err, "unknown object class `flower`; registered: plant, pole");
        assert!(r.register(reference::pole()).is_err(), "a name is registered once");
        let mut bad = reference::pole();
        bad.name = "bad".into();
        bad.folder = "bad".into();
        bad.aliases.clear();
        bad.distances_m = vec![1.0, 0.5];
        assert!(r.register(bad).unwrap_err().to_string().contains("ascending"));
    }

    #[test]
    fn a_declared_look_is_a_colour_the_viewer_can_draw() {
        let look = |colour: &str| ObjectClass {
            name: "post".into(),
            folder: "post".into(),
            look: Some(ClassLook {
                colour: colour.into(),
                shape: Shape::Square,
            }),
            ..super::reference::pole()
        };
        assert!(ClassRegistry::new().register(look("#1a2B3c")).is_ok());
        for bad in ["red", "#12345", "#1234567", "#12345g", "\"><b>"] {
            let err = ClassRegistry::new().register(look(bad)).unwrap_err().to_string();
            assert!(err.contains("its colour must be `#rrggbb`"), "{bad}: {err}");
        }
    }

    #[test]
    fn nearest_aspects_wrap_around() {
        let mut c = reference::pole();
        c.aspects_deg = (-180..180).step_by(30).collect();
        assert_eq!(c.nearest_aspect(14.0), 0);
        assert_eq!(c.nearest_aspect(16.0), 30);
        assert_eq!(c.nearest_aspect(179.0), -180);
        assert_eq!(c.nearest_aspect(-170.0), -180);
        assert_eq!(c.nearest_aspect(520.0), 150);
        assert_eq!(c.nearest_aspect(530.0), -180);
    }

    #[test]
    fn a_window_table_takes_the_recording_just_below() {
        let w = |a, b| Window { start_m: a, end_m: b };
        let t = WindowTable {
            windows: vec![(0.5, w(0.4, 0.7)), (1.0, w(0.9, 1.2))],
        };
        assert_eq!(t.reference_distance(0.2), 0.5);
        assert_eq!(t.reference_distance(0.99), 0.5);
        assert_eq!(t.reference_distance(1.0), 1.0);
        assert_eq!(t.reference_distance(7.0), 1.0);
        let mut pieces = Vec::new();
        t.pieces(1.0, 1.5, &mut pieces);
        assert_eq!(pieces.len(), 1);
        assert!(pieces[0].placement.to > pieces[0].from);
        assert_eq!(t.span(0.5), w(0.4, 0.7).samples());
    }
}
