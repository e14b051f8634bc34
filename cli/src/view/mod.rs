//! `brooks view TRACE.jsonl [TRACE2.jsonl] [--episode K] [--out FILE.html] [--serve]`: an
//! episode viewer in the browser.
//!
//! The traces are read and checked here ([`brooks::trace::read`]: a bad line is an error naming
//! the file and line, never a broken page), turned into the page's data ([`page`], whose
//! contract with the page is `PAGE.md`), and either inlined into one self-contained HTML file
//! ([`html`]) or served on 127.0.0.1 ([`serve`]), which fetches episodes as the reader picks
//! them. What only the task knows, the arena and the protocol's outcome labels, comes from the
//! run label of each trace's header through the task it names ([`run_context`]).

mod comparison;
mod html;
pub mod page;
mod run_context;
mod serve;

pub use html::render;
pub use run_context::RunContext;

use brooks::trace::read::{RecordedEpisode, TraceReadError, TraceReader};
use brooks_tasks::TaskRegistry;
use page::{episode_key, EpisodeSummary, EpisodeView, PageData, TraceIndex};
use std::collections::{BTreeMap, HashMap};
use std::error::Error;
use std::fs::File;
use std::io::{BufReader, Seek, SeekFrom};
use std::path::{Path, PathBuf};

/// A file page inlines episodes up to about this much data, shared between its traces; the
/// others are listed, and shown by `--episode K` or `--serve`.
pub const INLINE_BUDGET_BYTES: usize = 8 << 20;

#[derive(clap::Args)]
pub struct ViewArgs {
    /// JSON Lines traces (`brooks run … --trace FILE`); with two, the same episodes side by side.
    #[arg(required = true, num_args = 1..=2)]
    traces: Vec<PathBuf>,
    /// The episode to show first (its index in the `episode` lines); a file page then inlines
    /// only it.
    #[arg(long)]
    episode: Option<u64>,
    /// Write the page here (default: beside the first trace, with the extension `.html`).
    #[arg(long, conflicts_with = "serve")]
    out: Option<PathBuf>,
    /// Serve the page on 127.0.0.1 instead of writing a file (episodes are read on demand);
    /// stops on Ctrl-C.
    #[arg(long)]
    serve: bool,
    /// The port to serve on (default: a free one, printed).
    #[arg(long, requires = "serve", default_value_t = 0)]
    port: u16,
}

/// Where an episode starts in its trace file, and what the index says of it.
struct Located {
    summary: EpisodeSummary,
    /// Lines and bytes before it (where a reader resumes), and its header's line.
    line: usize,
    offset: u64,
    header_line: usize,
}

/// One trace file, indexed.
pub struct IndexedTrace {
    path: PathBuf,
    name: String,
    context: HashMap<String, RunContext>,
    episodes: Vec<Located>,
    /// The first episode's header label and loops: what a comparison checks.
    first_label: String,
    first_loops: Vec<String>,
}

impl IndexedTrace {
    fn display(&self) -> String {
        self.path.display().to_string()
    }

    /// The run context of its first episode.
    fn first_context(&self) -> Option<&RunContext> {
        self.context.get(&self.first_label)
    }

    fn index(&self) -> TraceIndex {
        let context = self.first_context();
        TraceIndex {
            name: self.name.clone(),
            task: context.and_then(|c| c.task.clone()),
            outcomes: context.map(|c| c.outcomes.clone()).unwrap_or_default(),
            episodes: self.episodes.iter().map(|e| e.summary.clone()).collect(),
        }
    }

    /// The run context of `episode`'s header label, built once per distinct label.
    fn context_of(&mut self, episode: &RecordedEpisode, tasks: &TaskRegistry) -> &RunContext {
        let label = &episode.header.label;
        if !self.context.contains_key(label) {
            let context = RunContext::of_label(label, &self.display(), tasks);
            self.context.insert(label.clone(), context);
        }
        &self.context[label]
    }

    /// The outcome of a recorded episode of this trace, as its task labels it.
    fn outcome(&mut self, episode: &RecordedEpisode, tasks: &TaskRegistry) -> Result<String, TraceReadError> {
        let path = self.display();
        self.context_of(episode, tasks).outcome(&path, episode, tasks)
    }

    /// Convert a recorded episode of this trace (number `trace` on the page), with the run
    /// context of its header's label.
    fn convert(
        &mut self,
        trace: usize,
        episode: &RecordedEpisode,
        tasks: &TaskRegistry,
    ) -> Result<EpisodeView, TraceReadError> {
        let path = self.display();
        let context = self.context_of(episode, tasks);
        let outcome = context.outcome(&path, episode, tasks)?;
        page::episode_view(&path, trace, episode, &context.rebuilt, outcome)
    }

    /// Read episode `k` again from the file (the served page asks for episodes one by one).
    pub fn episode_view(
        &mut self,
        trace: usize,
        k: u64,
        tasks: &TaskRegistry,
    ) -> Result<EpisodeView, Box<dyn Error + Send + Sync>> {
        let located = self
            .episodes
            .iter()
            .find(|e| e.summary.episode == k)
            .ok_or_else(|| format!("{} has no episode {k}", self.display()))?;
        let mut file = File::open(&self.path).map_err(|e| format!("{}: {e}", self.display()))?;
        file.seek(SeekFrom::Start(located.offset))
            .map_err(|e| format!("{}: {e}", self.display()))?;
        let mut reader = TraceReader::at(BufReader::new(file), self.display(), located.line, located.offset);
        let episode = reader
            .next_episode()?
            .filter(|e| e.header.episode == k)
            .ok_or_else(|| {
                format!(
                    "{}: episode {k} is no longer where it was (was the file rewritten?)",
                    self.display()
                )
            })?;
        Ok(self.convert(trace, &episode, tasks)?)
    }
}

/// What [`index_trace`] offers each converted episode: whether to keep it inline.
type Keep<'a> = dyn FnMut(&EpisodeView) -> Result<bool, serde_json::Error> + 'a;

/// Read a trace file through, checking every line, and index its episodes. With `keep`, each
/// episode is converted and offered to it, to be kept inline or not; without, only its
/// summary is made (its outcome labelled), its percepts skipped unread.
fn index_trace(
    path: &Path,
    trace: usize,
    tasks: &TaskRegistry,
    mut keep: Option<&mut Keep<'_>>,
) -> Result<(IndexedTrace, Vec<EpisodeView>), Box<dyn Error>> {
    let file = File::open(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let name = path
        .file_name()
        .map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into_owned());
    let mut indexed = IndexedTrace {
        path: path.to_path_buf(),
        name,
        context: HashMap::new(),
        episodes: Vec::new(),
        first_label: String::new(),
        first_loops: Vec::new(),
    };
    // Progress on stderr by bytes read (drawn only on a terminal): a large trace takes a while.
    let bytes = file.metadata().map_or(0, |m| m.len());
    let progress = indicatif::ProgressBar::new(bytes).with_style(
        indicatif::ProgressStyle::with_template("indexing {prefix} [{bar:30}] {bytes}/{total_bytes} · {elapsed}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    progress.set_prefix(indexed.name.clone());
    let mut reader = TraceReader::new(BufReader::new(file), path.display().to_string());
    if keep.is_none() {
        reader = reader.skip_percepts();
    }
    let mut kept = Vec::new();
    loop {
        let (line, offset) = reader.position();
        progress.set_position(offset);
        let Some(episode) = reader.next_episode()? else { break };
        // Pages, picker and server find an episode by its number: it must be one.
        if let Some(first) = indexed
            .episodes
            .iter()
            .find(|e| e.summary.episode == episode.header.episode)
        {
            return Err(format!(
                "{}:{}: episode {} again (its first header is on line {}); are two traces concatenated?",
                path.display(),
                episode.header_line,
                episode.header.episode,
                first.header_line
            )
            .into());
        }
        if indexed.episodes.is_empty() {
            indexed.first_label = episode.header.label.clone();
            indexed.first_loops = episode.header.loops.clone();
        }
        let (outcome, inline) = match keep.as_mut() {
            Some(keep) => {
                let view = indexed.convert(trace, &episode, tasks)?;
                let inline = keep(&view)?;
                let outcome = view.outcome.clone();
                if inline {
                    kept.push(view);
                }
                (outcome, inline)
            }
            None => (indexed.outcome(&episode, tasks)?, false),
        };
        indexed.episodes.push(Located {
            summary: EpisodeSummary {
                episode: episode.header.episode,
                seed: episode.header.seed,
                steps: episode.steps.len() as u64,
                outcome,
                inline,
            },
            line,
            offset,
            header_line: episode.header_line,
        });
    }
    progress.finish_and_clear();
    if indexed.episodes.is_empty() {
        return Err(format!("{}: no episodes in this trace", path.display()).into());
    }
    Ok((indexed, kept))
}

/// The page's title: the trace files' names.
fn title_of(traces: &[IndexedTrace]) -> String {
    let names: Vec<&str> = traces.iter().map(|t| t.name.as_str()).collect();
    format!("brooks view: {}", names.join(" vs "))
}

/// Build the page data of `paths`: every episode indexed, those inlined that `episode` names
/// (or, without it, as many as [`INLINE_BUDGET_BYTES`] allows, the first always).
pub fn build(
    paths: &[PathBuf],
    episode: Option<u64>,
    inline: bool,
    tasks: &TaskRegistry,
) -> Result<(PageData, Vec<IndexedTrace>), Box<dyn Error>> {
    if paths.is_empty() {
        return Err("brooks view needs a trace".into());
    }
    let mut traces = Vec::new();
    let mut episodes = BTreeMap::new();
    // The first trace's share of the budget; the others inline the same episodes, so that
    // every inlined episode can be seen side by side.
    let mut budget = INLINE_BUDGET_BYTES / paths.len();
    let mut wanted: Option<Vec<u64>> = None;
    for (t, path) in paths.iter().enumerate() {
        let first = t == 0;
        let mut taken = 0;
        let mut by_budget = |view: &EpisodeView| {
            if let Some(w) = &wanted {
                return Ok(w.contains(&view.episode));
            }
            // The first episode always; the next ones while they fit, in order.
            let size = serde_json::to_vec(view)?.len();
            let fits = taken == 0 || size <= budget;
            budget = if fits { budget.saturating_sub(size) } else { 0 };
            taken += usize::from(fits);
            Ok(fits)
        };
        // Served, or one episode asked for: the index alone, that episode read again after.
        let keep: Option<&mut Keep<'_>> = (inline && episode.is_none()).then_some(&mut by_budget);
        let (mut indexed, mut kept) = index_trace(path, t, tasks, keep)?;
        if let (true, Some(k)) = (inline, episode) {
            if indexed.episodes.iter().any(|e| e.summary.episode == k) {
                kept.push(indexed.episode_view(t, k, tasks).map_err(|e| e.to_string())?);
                if let Some(e) = indexed.episodes.iter_mut().find(|e| e.summary.episode == k) {
                    e.summary.inline = true;
                }
            }
        }
        if first {
            wanted = Some(kept.iter().map(|v| v.episode).collect());
        }
        for view in kept {
            episodes.insert(episode_key(t, view.episode), view);
        }
        traces.push(indexed);
    }
    let selected = match episode {
        Some(k) => {
            let numbers: Vec<u64> = traces[0].episodes.iter().map(|e| e.summary.episode).collect();
            if !numbers.contains(&k) {
                let has = match numbers.as_slice() {
                    [first, .., last] if numbers.len() > 8 => {
                        format!("{} episodes, from {first} to {last}", numbers.len())
                    }
                    few => few.iter().map(u64::to_string).collect::<Vec<_>>().join(", "),
                };
                return Err(format!("{}: no episode {k} (it has {has})", traces[0].display()).into());
            }
            k
        }
        None => traces[0].episodes[0].summary.episode,
    };
    let data = PageData {
        format: page::FORMAT,
        title: title_of(&traces),
        warnings: comparison::warnings(&traces),
        traces: traces.iter().map(IndexedTrace::index).collect(),
        episodes: inline.then_some(episodes),
        selected,
    };
    Ok((data, traces))
}

pub fn run(args: &ViewArgs, tasks: &TaskRegistry) -> Result<(), Box<dyn Error>> {
    if args.serve {
        let server = serve::listen(args.port)?;
        let (data, traces) = build(&args.traces, args.episode, false, tasks)?;
        return serve::serve(server, data, traces, tasks);
    }
    let (data, _) = build(&args.traces, args.episode, true, tasks)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.traces[0].with_extension("html"));
    let page = render(&data)?;
    std::fs::write(&out, &page).map_err(|e| format!("{}: {e}", out.display()))?;
    let inlined = data.episodes.as_ref().map_or(0, BTreeMap::len);
    let listed: usize = data.traces.iter().map(|t| t.episodes.len()).sum();
    println!(
        "wrote {} ({:.2} MB, {inlined} of {listed} episodes inline; open it in a browser)",
        out.display(),
        page.len() as f64 / 1e6
    );
    Ok(())
}
