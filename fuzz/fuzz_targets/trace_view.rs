//! The viewer's reader of traces on arbitrary bytes: `TraceReader` and the conversion to page
//! data must return an error naming a line, never panic, and whatever they accept must render
//! into a page whose inline data cannot close its script element.
#![no_main]

use brooks::trace::read::TraceReader;
use brooks_cli::view::page::{episode_key, episode_view, plain_outcome, PageData, TraceIndex, FORMAT};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let lines = data.iter().filter(|&&b| b == b'\n').count() + 1;
    let mut episodes = std::collections::BTreeMap::new();
    for read in TraceReader::new(data, "fuzz.jsonl") {
        match read {
            Ok(episode) => match episode_view("fuzz.jsonl", 0, &episode, None, None, plain_outcome(&episode)) {
                Ok(view) => {
                    episodes.insert(episode_key(0, view.episode), view);
                }
                Err(e) => assert!(e.line >= 1 && e.line <= lines, "{e}"),
            },
            Err(e) => {
                assert!(e.line >= 1 && e.line <= lines, "{e}");
                break;
            }
        }
    }
    let page = PageData {
        format: FORMAT,
        title: "fuzz".into(),
        traces: vec![TraceIndex { name: "fuzz.jsonl".into(), episodes: Vec::new() }],
        episodes: Some(episodes),
        selected: 0,
    };
    let html = brooks_cli::view::render(&page).expect("page data always serialises");
    let inline = html.split(r#"id="brooks-data">"#).nth(1).expect("the data element");
    let json = inline.split("</script>").next().expect("its end");
    assert!(serde_json::from_str::<serde_json::Value>(json).is_ok());
});
