//! The viewer in a real browser: Debian's Chromium, headless, driven over WebDriver by
//! chromedriver. A page is made from fresh traces (the SEN's reference bat flying a 1000-step
//! episode with `fixed:avoid`, and the echo rule on the same seeds), opened from disk and
//! served, and checked through its test hook (`window.brooksView`, `cli/src/view/PAGE.md`)
//! against the traces: episode length, the driver at several steps, the pose after `goto`, the
//! cues, the first step where the two arbiters' decisions differ, no console error, the first
//! frame within a second. It writes a screenshot.
//!
//! `.ci/run` installs `chromium` and `chromium-driver` and sets `BROOKS_BROWSER_TESTS=required`,
//! so that in CI a missing browser fails the test; elsewhere it skips with a message.

mod common;

use brooks::trace::read::{RecordedEpisode, TraceReader};
use common::{brooks, fixture_trace, Server};
use serde_json::{json, Value};
use std::io::BufReader;
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const CHROMIUM: &str = "/usr/bin/chromium";
const CHROMEDRIVER: &str = "/usr/bin/chromedriver";

fn tool(var: &str, default: &str) -> Option<PathBuf> {
    let path = std::env::var_os(var).map_or_else(|| PathBuf::from(default), PathBuf::from);
    path.exists().then_some(path)
}

/// Chromium and chromedriver, or `None` (and a message) where they are not installed.
fn browser() -> Option<(PathBuf, PathBuf)> {
    match (
        tool("BROOKS_CHROMIUM", CHROMIUM),
        tool("BROOKS_CHROMEDRIVER", CHROMEDRIVER),
    ) {
        (Some(c), Some(d)) => Some((c, d)),
        _ if std::env::var("BROOKS_BROWSER_TESTS").as_deref() == Ok("required") => {
            panic!("BROOKS_BROWSER_TESTS=required but {CHROMIUM} or {CHROMEDRIVER} is missing (apt-get install chromium chromium-driver)")
        }
        _ => {
            eprintln!("skipped: no {CHROMIUM} and {CHROMEDRIVER} (Debian: apt-get install chromium chromium-driver; or set BROOKS_CHROMIUM, BROOKS_CHROMEDRIVER)");
            None
        }
    }
}

/// One browser test at a time: they would share the 2 cores of CI, and one of them is timed.
fn one_at_a_time() -> std::sync::MutexGuard<'static, ()> {
    static ONE: std::sync::Mutex<()> = std::sync::Mutex::new(());
    ONE.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

fn run_ok(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn fresh_trace(dir: &Path, arbiter: &str) -> (PathBuf, Vec<RecordedEpisode>) {
    let (path, _) = fixture_trace(dir, arbiter, 3, true);
    let file = std::fs::File::open(&path).unwrap();
    let episodes = TraceReader::new(BufReader::new(file), path.display().to_string())
        .collect::<Result<Vec<_>, _>>()
        .unwrap();
    (path, episodes)
}

fn free_port() -> u16 {
    TcpListener::bind(("127.0.0.1", 0))
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// A WebDriver session on a chromedriver of our own; both end when it drops.
struct Browser {
    driver: Child,
    base: String,
}

impl Browser {
    fn start(chromium: &Path, chromedriver: &Path) -> Self {
        let port = free_port();
        let driver = Command::new(chromedriver)
            .arg(format!("--port={port}"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let root = format!("http://127.0.0.1:{port}");
        let deadline = Instant::now() + Duration::from_secs(20);
        while ureq::get(&format!("{root}/status")).call().is_err() {
            assert!(Instant::now() < deadline, "chromedriver did not start");
            std::thread::sleep(Duration::from_millis(100));
        }
        let profile = std::env::temp_dir().join(format!("brooks-view-chromium-{port}"));
        // The flags the machine's notes give for a closed network: no background connections.
        let args = [
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--disable-dev-shm-usage",
            "--window-size=1500,1250",
            &format!("--user-data-dir={}", profile.display()),
        ];
        let capabilities = json!({"capabilities": {"alwaysMatch": {
            "browserName": "chrome",
            "goog:chromeOptions": {"binary": chromium, "args": args},
            "goog:loggingPrefs": {"browser": "ALL"},
        }}});
        let created = post(&format!("{root}/session"), capabilities);
        let id = created["sessionId"]
            .as_str()
            .unwrap_or_else(|| panic!("no session: {created}"));
        Self {
            driver,
            base: format!("{root}/session/{id}"),
        }
    }

    fn open(&self, url: &str) {
        post(&format!("{}/url", self.base), json!({ "url": url }));
    }

    /// Run `script` (a function body; a returned promise is awaited) in the page.
    fn eval(&self, script: &str) -> Value {
        post(
            &format!("{}/execute/sync", self.base),
            json!({"script": script, "args": []}),
        )
    }

    /// Wait for the page's hook to say the first frame is drawn.
    fn wait_ready(&self) {
        let deadline = Instant::now() + Duration::from_secs(30);
        while self.eval("return !!(window.brooksView && window.brooksView.ready);") != json!(true) {
            let errors = self.eval("return window.brooksView ? window.brooksView.errors : null;");
            assert!(
                Instant::now() < deadline,
                "the page never became ready; errors: {errors}; log: {:?}",
                self.log()
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// The browser console since the last call.
    fn log(&self) -> Vec<Value> {
        let log = post(&format!("{}/se/log", self.base), json!({"type": "browser"}));
        log.as_array().cloned().unwrap_or_default()
    }

    fn screenshot(&self, path: &Path) {
        use base64::Engine as _;
        let shot = ureq::get(&format!("{}/screenshot", self.base))
            .call()
            .unwrap()
            .into_json::<Value>()
            .unwrap();
        let png = base64::engine::general_purpose::STANDARD
            .decode(shot["value"].as_str().unwrap())
            .unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        std::fs::write(path, png).unwrap();
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        let _ = ureq::delete(&self.base).call();
        let _ = self.driver.kill();
        let _ = self.driver.wait();
    }
}

fn post(url: &str, body: Value) -> Value {
    match ureq::post(url).send_json(body) {
        Ok(response) => response.into_json::<Value>().unwrap()["value"].clone(),
        Err(ureq::Error::Status(code, response)) => {
            panic!("{url}: HTTP {code}: {}", response.into_string().unwrap_or_default())
        }
        Err(e) => panic!("{url}: {e}"),
    }
}

/// The console's errors (level SEVERE), but the page's own favicon request, which a page
/// opened from disk makes in some Chromium versions.
fn console_errors(log: &[Value]) -> Vec<String> {
    log.iter()
        .filter(|entry| entry["level"] == "SEVERE")
        .map(|entry| entry["message"].as_str().unwrap_or_default().to_string())
        .filter(|m| !m.contains("favicon.ico"))
        .collect()
}

/// The first step at which two episodes' decisions differ (the loop that drove, or the command
/// a fusion gave).
fn first_difference(a: &RecordedEpisode, b: &RecordedEpisode) -> Option<usize> {
    a.steps.iter().zip(&b.steps).position(|(x, y)| {
        x.decision.selected() != y.decision.selected() || (x.decision.selected().is_none() && x.command != y.command)
    })
}

/// Check the page's hook against a recorded episode at several steps.
fn check_episode(browser: &Browser, episode: &RecordedEpisode) {
    let n = episode.steps.len();
    assert_eq!(browser.eval("return window.brooksView.length;"), json!(n));
    assert_eq!(
        browser.eval("return window.brooksView.episode;"),
        json!(episode.header.episode)
    );
    for t in [0, 1, n / 3, n / 2, n - 2, n - 1] {
        let shown = browser.eval(&format!("return window.brooksView.goto({t});"));
        assert_eq!(shown, json!(t));
        let step = &episode.steps[t];
        let driver = step
            .decision
            .selected()
            .map_or("fused", |i| episode.header.loops[i].as_str());
        assert_eq!(
            browser.eval("return window.brooksView.driver();"),
            json!(driver),
            "driver at step {t}"
        );
        let pose = browser.eval("return window.brooksView.pose();");
        let recorded = &step.info["pose"];
        // As numbers: the driver may send a whole 0.0 back as the integer 0.
        for (page, trace) in [("x", "x_m"), ("y", "y_m"), ("heading", "heading_rad")] {
            assert_eq!(pose[page].as_f64(), recorded[trace].as_f64(), "{page} after goto({t})");
        }
        let cues = browser.eval("return window.brooksView.cues();");
        for (name, value) in step.cues.as_object().unwrap() {
            let want = value.as_f64().unwrap();
            let got = cues[name].as_f64().unwrap_or(f64::NAN);
            assert!(
                (got - want).abs() <= 1e-6 * want.abs().max(1.0),
                "cue {name} at step {t}: {got} vs {want}"
            );
        }
    }
    // Past the end, the page stays on the last step.
    assert_eq!(
        browser.eval(&format!("return window.brooksView.goto({});", n + 10)),
        json!(n - 1)
    );
    let outcome = browser.eval("return window.brooksView.outcome();");
    assert!(outcome.as_str().is_some_and(|o| !o.is_empty()), "{outcome}");
}

/// A loop and rule name that would run script if a page put it into HTML as markup (written
/// into JSON, hence the escaped quotes).
const INJECTED: &str = r#"<img src=x onerror=\"window.injected=1\">"#;

/// Keys, play and the outcome filter change the step and the picker as a reader expects.
fn check_controls(browser: &Browser, n: usize) {
    let key = |k: &str, shift: bool| {
        browser.eval(&format!(
            "document.body.dispatchEvent(new KeyboardEvent('keydown', {{key: '{k}', shiftKey: {shift}, bubbles: true}})); return window.brooksView.step;"
        ))
    };
    browser.eval("return window.brooksView.goto(10);");
    assert_eq!(key("ArrowRight", false), json!(11));
    assert_eq!(key("ArrowLeft", true), json!(1));
    assert_eq!(key("End", false), json!(n - 1));
    assert_eq!(key("Home", false), json!(0));
    // Space plays: the step moves on by itself, and Space again stops it.
    key(" ", false);
    std::thread::sleep(Duration::from_millis(400));
    let playing = key(" ", false).as_u64().unwrap();
    assert!(playing > 0, "play did not advance");
    std::thread::sleep(Duration::from_millis(200));
    assert_eq!(
        browser.eval("return window.brooksView.step;"),
        json!(playing),
        "pause did not stop"
    );
    // Filtering by the shown episode's outcome keeps it; the picker lists only that outcome.
    let listed = browser.eval(
        "const f = document.querySelector('#filter'); f.value = window.brooksView.outcome(); \
         f.dispatchEvent(new Event('change')); \
         return [...document.querySelector('#episode').options].filter(o => !o.hidden && !o.disabled).map(o => o.text);",
    );
    let outcome = browser.eval("return window.brooksView.outcome();");
    let listed = listed.as_array().unwrap();
    assert!(!listed.is_empty());
    assert!(
        listed
            .iter()
            .all(|o| o.as_str().unwrap().contains(outcome.as_str().unwrap())),
        "{listed:?}"
    );
    browser.eval(
        "const f = document.querySelector('#filter'); f.value = 'all'; f.dispatchEvent(new Event('change')); return 0;",
    );
}

#[test]
fn the_page_shows_the_traces_steps_in_chromium() {
    let Some((chromium, chromedriver)) = browser() else {
        return;
    };
    let _one = one_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let (avoid_path, avoid) = fresh_trace(dir.path(), "fixed:avoid");
    let (rule_path, rule) = fresh_trace(dir.path(), "rule");
    // The fixture's seed gives an episode that avoids until the 1000-step limit.
    let long = avoid.iter().max_by_key(|e| e.steps.len()).unwrap();
    assert!(
        long.steps.len() >= 1000,
        "the longest episode has {} steps",
        long.steps.len()
    );
    let k = long.header.episode;
    let page = dir.path().join("page.html");
    run_ok(
        brooks()
            .arg("view")
            .args([&avoid_path, &rule_path])
            .args(["--episode", &k.to_string(), "--out"])
            .arg(&page),
    );
    let bytes = std::fs::metadata(&page).unwrap().len();
    println!(
        "page of a {}-step episode (two traces, percepts): {:.2} MB",
        long.steps.len(),
        bytes as f64 / 1e6
    );
    assert!(bytes <= 2_000_000, "{bytes} bytes");

    let browser = Browser::start(&chromium, &chromedriver);
    browser.open(&format!("file://{}", page.display()));
    browser.wait_ready();
    let first_frame_ms = browser.eval("return window.brooksView.firstFrameMs;").as_f64().unwrap();
    println!("first frame drawn {first_frame_ms:.0} ms after navigation");
    assert!(first_frame_ms < 1000.0, "first frame after {first_frame_ms} ms");
    check_episode(&browser, long);
    let rule_k = rule.iter().find(|e| e.header.episode == k).unwrap();
    assert_eq!(
        rule_k.header.seed, long.header.seed,
        "the two traces fly the same seeds"
    );
    let expected = first_difference(long, rule_k);
    assert!(expected.is_some());
    assert_eq!(
        browser.eval("return window.brooksView.firstDifference();"),
        json!(expected)
    );
    // The reader's controls: keys, play, the outcome filter.
    check_controls(&browser, long.steps.len());
    // A quarter of the way through, as a reader would look at it.
    browser.eval(&format!("return window.brooksView.goto({});", long.steps.len() / 4));
    let shot = Path::new(env!("CARGO_TARGET_TMPDIR")).join("view-screenshot.png");
    browser.screenshot(&shot);
    println!("screenshot: {}", shot.display());
    assert_eq!(browser.eval("return window.brooksView.errors;"), json!([]));
    let errors = console_errors(&browser.log());
    assert!(errors.is_empty(), "console errors: {errors:?}");

    // Names from a trace are text, never markup.
    let hostile = dir.path().join("hostile.jsonl");
    let text = std::fs::read_to_string(&rule_path).unwrap();
    std::fs::write(
        &hostile,
        text.replace(r#""loops":["avoid","#, &format!(r#""loops":["{INJECTED}","#))
            .replace(r#""rule":"extended-echo""#, &format!(r#""rule":"{INJECTED}""#)),
    )
    .unwrap();
    let hostile_page = dir.path().join("hostile.html");
    run_ok(
        brooks()
            .arg("view")
            .arg(&hostile)
            .args(["--episode", &k.to_string(), "--out"])
            .arg(&hostile_page),
    );
    browser.open(&format!("file://{}", hostile_page.display()));
    browser.wait_ready();
    let t = rule_k
        .steps
        .iter()
        .position(|s| s.decision.selected() == Some(0))
        .unwrap();
    browser.eval(&format!("return window.brooksView.goto({t});"));
    assert_eq!(
        browser.eval("return window.brooksView.driver();"),
        json!(INJECTED.replace("\\", ""))
    );
    for t in [0, rule_k.steps.len() - 1] {
        browser.eval(&format!("return window.brooksView.goto({t});"));
    }
    assert_eq!(
        browser.eval("return window.injected === undefined && !document.querySelector('img');"),
        json!(true)
    );

    // The served page: the index, then each episode fetched as it is picked.
    let server = Server::start(&[&avoid_path]);
    browser.open(&server.url);
    browser.wait_ready();
    check_episode(&browser, &avoid[0]);
    check_controls(&browser, avoid[0].steps.len());
    for episode in &avoid[1..] {
        browser.eval(&format!("return window.brooksView.select({});", episode.header.episode));
        check_episode(&browser, episode);
    }
    assert_eq!(browser.eval("return window.brooksView.errors;"), json!([]));
    let errors = console_errors(&browser.log());
    assert!(errors.is_empty(), "console errors on the served page: {errors:?}");
}

/// `brooks run SPEC --episodes N --seed 1 --trace FILE` (percepts too), for a page.
fn record(dir: &Path, spec: &str, name: &str, arbiter: &str, episodes: u32) -> PathBuf {
    let spec = format!("{}/../{spec}", env!("CARGO_MANIFEST_DIR"));
    let path = dir.join(format!("{name}.jsonl"));
    run_ok(
        brooks()
            .args(["run", &spec, "--arbiter", arbiter, "--seed", "1", "--trace-percepts"])
            .args(["--episodes", &episodes.to_string(), "--trace"])
            .arg(&path),
    );
    path
}

#[test]
fn a_docking_page_and_a_page_of_two_experiments_in_chromium() {
    let Some((chromium, chromedriver)) = browser() else {
        return;
    };
    let _one = one_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let meadow = record(dir.path(), "docking/specs/meadow.toml", "meadow", "utility", 2);
    let page = dir.path().join("meadow.html");
    run_ok(brooks().arg("view").arg(&meadow).arg("--out").arg(&page));
    let browser = Browser::start(&chromium, &chromedriver);
    browser.open(&format!("file://{}", page.display()));
    browser.wait_ready();
    // The meadow drawn from the docking task: its flower among the plants, the field of view,
    // both ears' envelopes and the spectrum, the outcome a docking label in its colour.
    let shown = browser.eval(
        "const legend = document.querySelector('.legend').textContent; \
         return {legend, env: document.querySelectorAll('canvas.env').length, \
                 fall: document.querySelectorAll('canvas.fall').length, \
                 channels: [...document.querySelectorAll('.chan-fig figcaption')].map(f => f.textContent), \
                 badge: document.querySelector('.badge').className, \
                 outcome: window.brooksView.outcome(), warnings: window.brooksView.warnings};",
    );
    let legend = shown["legend"].as_str().unwrap();
    for part in ["flower", "plant", "field of view", "avoid", "search", "dock"] {
        assert!(legend.contains(part), "no {part} in the legend: {legend}");
    }
    assert_eq!((shown["env"].clone(), shown["fall"].clone()), (json!(1), json!(1)));
    assert!(
        shown["channels"][0].as_str().is_some_and(|c| c.starts_with("spectrum")),
        "{shown}"
    );
    let outcome = shown["outcome"].as_str().unwrap();
    let labels = ["docked", "collision", "wrong_side", "lost", "timeout"];
    assert!(labels.contains(&outcome), "{outcome}");
    let colour = if outcome == "docked" { "good" } else { "bad" };
    assert!(shown["badge"].as_str().unwrap().contains(colour), "{shown}");
    assert_eq!(shown["warnings"], json!([]));
    assert_eq!(browser.eval("return window.brooksView.errors;"), json!([]));
    browser.eval("return window.brooksView.goto(Math.floor(window.brooksView.length * 0.8));");
    let shot = Path::new(env!("CARGO_TARGET_TMPDIR")).join("view-docking-screenshot.png");
    browser.screenshot(&shot);
    println!("screenshot: {}", shot.display());

    // The box maze beside the donut maze: drawn, with the warning on the page.
    let boxed = record(dir.path(), "specs/experiments/box-maze.toml", "box", "rule", 1);
    let donut = record(dir.path(), "specs/experiments/donut-maze.toml", "donut", "rule", 1);
    let both = dir.path().join("both.html");
    run_ok(brooks().arg("view").args([&boxed, &donut]).arg("--out").arg(&both));
    browser.open(&format!("file://{}", both.display()));
    browser.wait_ready();
    let warned = browser.eval(
        "const w = document.querySelector('#warnings'); \
         return {hidden: w.hidden, text: w.textContent, columns: document.querySelectorAll('section.col').length};",
    );
    assert_eq!(warned["hidden"], json!(false), "{warned}");
    assert_eq!(warned["columns"], json!(2));
    let text = warned["text"].as_str().unwrap();
    assert!(
        text.contains("different experiments (`box-maze` and `donut-maze`)") && text.contains("different arenas"),
        "{text}"
    );
    assert_eq!(browser.eval("return window.brooksView.errors;"), json!([]));
    let errors = console_errors(&browser.log());
    assert!(errors.is_empty(), "console errors: {errors:?}");
}

/// A trace of `episodes` episodes of `steps` steps each, written directly (a toy world's: no
/// run label, a two-loop arbiter alternating), percepts of 50 bins per ear.
fn generated_trace(path: &Path, episodes: u64, steps: u64) {
    use std::io::Write as _;
    let mut out = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let bins = vec!["0.25"; 50].join(",");
    for k in 0..episodes {
        writeln!(
            out,
            r#"{{"type":"episode","episode":{k},"seed":{},"loops":["avoid","approach"],"arbiter":"toy"}}"#,
            1000 + k
        )
        .unwrap();
        writeln!(
            out,
            r#"{{"type":"reset","episode":{k},"info":{{"pose":{{"x_m":0.0,"y_m":0.0,"heading_rad":0.0}}}}}}"#
        )
        .unwrap();
        for t in 0..steps {
            let (driver, last) = (t % 2, t + 1 == steps);
            writeln!(
                out,
                r#"{{"type":"step","episode":{k},"step":{t},"percept":{{"left":[{bins}],"right":[{bins}]}},"cues":{{"onset_distance_m":1.5,"iid_db":0.5}},"proposals":[{{"linear_m_s":1.0,"angular_rad_s":0.5}},{{"linear_m_s":2.0,"angular_rad_s":0.0}}],"decision":{{"choice":{{"select":{driver}}},"reasons":{{}}}},"command":{{"linear_m_s":1.0,"angular_rad_s":0.0}},"reward":0.0,"terminated":{last},"truncated":false,"info":{{"pose":{{"x_m":{x},"y_m":0.0,"heading_rad":0.0}}}}}}"#,
                x = t as f64 * 0.02
            )
            .unwrap();
        }
        writeln!(
            out,
            r#"{{"type":"end","episode":{k},"steps":{steps},"total_reward":0.0,"terminated":true,"truncated":false}}"#
        )
        .unwrap();
    }
}

#[test]
fn switching_episodes_of_a_1000_episode_trace_takes_under_200_ms() {
    let Some((chromium, chromedriver)) = browser() else {
        return;
    };
    let _one = one_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let trace = dir.path().join("many.jsonl");
    generated_trace(&trace, 1000, 200);
    let server = Server::start(&[&trace]);
    let browser = Browser::start(&chromium, &chromedriver);
    browser.open(&server.url);
    browser.wait_ready();
    // In the page: the time from asking for an episode to its first frame drawn.
    let times = browser.eval(
        "return (async () => { const ms = []; \
           for (const k of [500, 3, 999, 250, 750, 1, 640, 120, 880, 42]) { \
             const t0 = performance.now(); await window.brooksView.select(k); ms.push(performance.now() - t0); } \
           return ms; })();",
    );
    let mut ms: Vec<f64> = times.as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    ms.sort_by(f64::total_cmp);
    let median = ms[ms.len() / 2];
    println!(
        "switching episode (1000-episode trace, served): median {median:.0} ms, max {:.0} ms",
        ms[ms.len() - 1]
    );
    assert!(median <= 200.0, "median {median} ms: {ms:?}");
    assert_eq!(browser.eval("return window.brooksView.episode;"), json!(42));
    assert_eq!(browser.eval("return window.brooksView.errors;"), json!([]));
}
