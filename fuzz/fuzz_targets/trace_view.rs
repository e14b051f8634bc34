//! The viewer's reader of traces on arbitrary bytes: `TraceReader` and the conversion to page
//! data must return an error naming a line, never panic, and whatever they accept must render
//! into a page whose inline data cannot close its script element. The reader that skips
//! percepts must read the same episodes, and fail at the same line, as the one that keeps them,
//! but where the fault lies inside a percept it does not read.
#![no_main]

use brooks::trace::read::TraceReader;
use brooks_cli::view::page::{episode_key, episode_view, plain_outcome, PageData, Rebuilt, TraceIndex, FORMAT};
use brooks_tasks::PerceptChannel;
use libfuzzer_sys::fuzz_target;

fn channel(name: &str, pointer: &str) -> PerceptChannel {
    PerceptChannel {
        name: name.into(),
        pointer: pointer.into(),
        description: String::new(),
    }
}

fuzz_target!(|data: &[u8]| {
    let lines = data.iter().filter(|&&b| b == b'\n').count() + 1;
    // Both layouts: the envelope at the percept's top (the reference bat), and a task's
    // channels nested (docking's envelope and spectrum).
    let layouts = [
        Rebuilt::default(),
        Rebuilt {
            channels: vec![
                channel("envelope", "/envelope"),
                channel("spectrum", "/spectrum/power"),
                channel("top", ""),
            ],
            ..Rebuilt::default()
        },
    ];
    let mut episodes = std::collections::BTreeMap::new();
    let mut skipping = TraceReader::new(data, "fuzz.jsonl").skip_percepts();
    for read in TraceReader::new(data, "fuzz.jsonl") {
        let skipped = skipping.next();
        match (&read, &skipped) {
            (Ok(a), Some(Ok(b))) => {
                assert_eq!(a.steps.len(), b.steps.len());
                assert!(a
                    .steps
                    .iter()
                    .zip(&b.steps)
                    .all(|(x, y)| x.info == y.info && y.percept.is_none()));
            }
            (Err(a), Some(Err(b))) => assert_eq!(a.line, b.line, "{a} vs {b}"),
            // A fault in a percept (a number JSON cannot hold) that the skipping reader did not
            // read: from here on the two readers read different episodes.
            (Err(_), Some(Ok(_))) => break,
            _ => panic!("the readers disagree: {read:?} vs {skipped:?}"),
        }
        match read {
            Ok(episode) => {
                for rebuilt in &layouts {
                    match episode_view("fuzz.jsonl", 0, &episode, rebuilt, plain_outcome(&episode)) {
                        Ok(view) => {
                            episodes.insert(episode_key(0, view.episode), view);
                        }
                        Err(e) => assert!(e.line >= 1 && e.line <= lines, "{e}"),
                    }
                }
            }
            Err(e) => {
                assert!(e.line >= 1 && e.line <= lines, "{e}");
                break;
            }
        }
    }
    let page = PageData {
        format: FORMAT,
        title: "fuzz".into(),
        warnings: vec!["</script><b>".into()],
        traces: vec![TraceIndex {
            name: "fuzz.jsonl".into(),
            task: None,
            outcomes: Vec::new(),
            episodes: Vec::new(),
        }],
        episodes: Some(episodes),
        selected: 0,
    };
    let html = brooks_cli::view::render(&page).expect("page data always serialises");
    let inline = html.split(r#"id="brooks-data">"#).nth(1).expect("the data element");
    let json = inline.split("</script>").next().expect("its end");
    assert!(serde_json::from_str::<serde_json::Value>(json).is_ok());
});
