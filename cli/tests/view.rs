//! `brooks view` end to end, without a browser: pages from fresh traces, clear errors for bad
//! traces, and the served page's data. (`view_browser.rs` drives the page in Chromium.)

mod common;

use brooks::trace::read::TraceReader;
use common::{brooks, fixture_trace, inline_data, Server};
use std::io::{BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};

/// A fresh trace of `episodes` episodes of the fixture under `arbiter`.
fn trace(dir: &Path, arbiter: &str, episodes: u32, percepts: bool) -> PathBuf {
    fixture_trace(dir, arbiter, episodes, percepts).0
}

#[test]
fn a_page_holds_every_episode_of_a_fresh_trace_and_its_steps() {
    let dir = tempfile::tempdir().unwrap();
    let (path, run) = fixture_trace(dir.path(), "rule", 3, false);
    let out_file = dir.path().join("page.html");
    let out = brooks()
        .arg("view")
        .arg(&path)
        .arg("--out")
        .arg(&out_file)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let page = std::fs::read_to_string(&out_file).unwrap();
    let data = inline_data(&page);
    assert_eq!(data["format"], "brooks-view/1");
    let recorded: Vec<_> = TraceReader::new(BufReader::new(std::fs::File::open(&path).unwrap()), "t")
        .collect::<Result<_, _>>()
        .unwrap();
    assert_eq!(data["traces"][0]["episodes"].as_array().unwrap().len(), recorded.len());
    for episode in &recorded {
        let view = &data["episodes"][format!("0/{}", episode.header.episode)];
        assert_eq!(view["n"].as_u64(), Some(episode.steps.len() as u64));
        assert_eq!(view["loops"], serde_json::json!(["avoid", "approach"]));
        let last = episode.steps.last().unwrap();
        assert_eq!(
            view["x"].as_array().unwrap().last().unwrap().as_f64(),
            last.info["pose"]["x_m"].as_f64()
        );
        // The box arena came back from the run label: its plants and the field of view.
        assert!(view["arena"]["objects"].as_array().unwrap().len() > 50);
        assert_eq!(view["arena"]["view"]["range_m"], 2.5);
    }
    // The protocol's labels, relabelled from the trace, count as `brooks run` counted them.
    let labels: Vec<&str> = data["traces"][0]["episodes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["outcome"].as_str().unwrap())
        .collect();
    for (label, rate) in run["rates"].as_object().unwrap() {
        if ["collision", "relaxed_success"].contains(&label.as_str()) {
            continue;
        }
        let share = labels.iter().filter(|l| **l == label).count() as f64 / labels.len() as f64;
        assert_eq!(Some(share), rate.as_f64(), "{label}: {labels:?} against {run}");
    }
    // No percepts recorded: the page says so instead of drawing ears.
    assert!(data["episodes"]["0/0"]["percept"].is_null());
}

#[test]
fn bad_traces_get_an_error_naming_the_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let good = std::fs::read_to_string(trace(dir.path(), "fixed:avoid", 1, false)).unwrap();
    let lines: Vec<&str> = good.lines().collect();
    let n = lines.len();
    let twice = format!("{good}{good}");
    // (name, text, the line the error must name, what it must say)
    let cases: Vec<(&str, String, Option<usize>, &str)> = vec![
        ("truncated", lines[..n - 1].join("\n"), Some(n - 1), "truncated"),
        (
            "cut-line",
            format!("{}\n{}", lines[..3].join("\n"), &lines[3][..50]),
            Some(4),
            "not a JSON line",
        ),
        (
            "not-json",
            format!("{}\nhello\n{}", lines[..2].join("\n"), lines[2..].join("\n")),
            Some(3),
            "not a JSON line",
        ),
        (
            "missing",
            good.replacen(r#""proposals":"#, r#""proposal":"#, 1),
            Some(3),
            "missing field `proposals`",
        ),
        (
            "older",
            [&lines[..1], &lines[2..]].concat().join("\n"),
            Some(2),
            "older format",
        ),
        ("twice", twice, Some(n + 1), "episode 0 again"),
        ("empty", String::new(), None, "no episodes"),
    ];
    for (name, text, line, expected) in cases {
        let path = dir.path().join(format!("{name}.jsonl"));
        std::fs::write(&path, text).unwrap();
        let out = brooks().arg("view").arg(&path).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{name}: {stderr}");
        let at = match line {
            Some(line) => format!("{}:{line}: ", path.display()),
            None => format!("{}: ", path.display()),
        };
        assert!(stderr.contains(&at), "{name}: {stderr} (wanted {at})");
        assert!(stderr.contains(expected), "{name}: {stderr}");
        assert!(!path.with_extension("html").exists(), "{name}: a page was written");
    }
    // An episode the trace does not have is named, with those it has.
    let path = dir.path().join("good.jsonl");
    std::fs::write(&path, &good).unwrap();
    let out = brooks()
        .arg("view")
        .arg(&path)
        .args(["--episode", "9"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("no episode 9 (it has 0)"), "{stderr}");
}

/// One HTTP/1.0 GET on 127.0.0.1 (the response's status line and body; 1.0, so that the body
/// comes whole, not chunked).
fn get(port: u16, path: &str) -> (String, String) {
    get_as(port, path, &format!("127.0.0.1:{port}"))
}

/// The same, with this `Host` header.
fn get_as(port: u16, path: &str, host: &str) -> (String, String) {
    let mut stream = TcpStream::connect(("127.0.0.1", port)).unwrap();
    write!(stream, "GET {path} HTTP/1.0\r\nHost: {host}\r\n\r\n").unwrap();
    let mut response = String::new();
    stream.read_to_string(&mut response).unwrap();
    let (head, body) = response.split_once("\r\n\r\n").unwrap();
    (head.lines().next().unwrap().to_string(), body.to_string())
}

#[test]
fn the_served_page_fetches_its_index_and_each_episode() {
    let dir = tempfile::tempdir().unwrap();
    let path = trace(dir.path(), "rule", 2, true);
    let server = Server::start(&[&path]);
    let port = server.port;
    let (status, page) = get(port, "/");
    assert!(status.contains("200"), "{status}");
    assert!(page.contains(r#"id="brooks-data">null</script>"#));
    let (_, index) = get(port, "/index.json");
    let index: serde_json::Value = serde_json::from_str(&index).unwrap();
    assert!(index.get("episodes").is_none());
    let summaries = index["traces"][0]["episodes"].as_array().unwrap().clone();
    assert_eq!(summaries.len(), 2);
    for s in &summaries {
        let (status, body) = get(port, &format!("/episode/0/{}.json", s["episode"]));
        assert!(status.contains("200"), "{status}: {body}");
        let view: serde_json::Value = serde_json::from_str(&body).unwrap();
        assert_eq!(view["n"], s["steps"]);
        assert_eq!(view["percept"]["bins"], 50);
    }
    let (status, _) = get(port, "/episode/0/77.json");
    assert!(status.contains("404"), "{status}");
    // A page of another site whose name re-points to the loopback reads nothing.
    let (status, _) = get_as(port, "/index.json", &format!("rebound.example:{port}"));
    assert!(status.contains("403"), "{status}");
}

#[test]
fn serving_on_a_busy_port_fails_before_reading_the_trace() {
    let taken = std::net::TcpListener::bind(("127.0.0.1", 0)).unwrap();
    let port = taken.local_addr().unwrap().port().to_string();
    // No such file: had the trace been read first, that would be the error.
    let o = brooks()
        .args(["view", "--serve", "--port", &port, "no-such-trace.jsonl"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains(&format!("cannot listen on 127.0.0.1:{port}")), "{err}");
}

#[test]
fn traces_are_unchanged_by_the_percept_flag_but_for_the_percepts() {
    let dir = tempfile::tempdir().unwrap();
    let plain = std::fs::read_to_string(trace(dir.path(), "rule", 1, false)).unwrap();
    let with = dir.path().join("with");
    std::fs::create_dir(&with).unwrap();
    let with = std::fs::read_to_string(trace(&with, "rule", 1, true)).unwrap();
    assert!(!plain.contains(r#""percept":"#));
    assert!(with.contains(r#""percept":"#));
    let without_percepts = |text: &str| -> Vec<serde_json::Value> {
        text.lines()
            .map(|l| {
                let mut v: serde_json::Value = serde_json::from_str(l).unwrap();
                v.as_object_mut().unwrap().remove("percept");
                v
            })
            .collect()
    };
    assert_eq!(without_percepts(&with), without_percepts(&plain));
}
