//! What makes a side-by-side comparison of two traces doubtful, said on the page: runs of
//! different experiments, tasks, arenas, loop sets, echo banks or seeds. The page still draws
//! them side by side (loops matched by name), where that makes sense.

use super::IndexedTrace;
use std::collections::BTreeSet;

/// The warnings of comparing the first trace with each other one.
pub fn warnings(traces: &[IndexedTrace]) -> Vec<String> {
    let Some((first, others)) = traces.split_first() else {
        return Vec::new();
    };
    others.iter().flat_map(|other| pair(first, other)).collect()
}

fn pair(a: &IndexedTrace, b: &IndexedTrace) -> Vec<String> {
    let names = format!("`{}` and `{}`", a.name, b.name);
    let mut out = Vec::new();
    let (ca, cb) = (a.first_context(), b.first_context());
    let (ra, rb) = (ca.and_then(|c| c.run.as_ref()), cb.and_then(|c| c.run.as_ref()));
    match (ra, rb) {
        (Some(ra), Some(rb)) => {
            if ra.experiment != rb.experiment {
                out.push(format!(
                    "{names} are runs of different experiments (`{}` and `{}`)",
                    ra.experiment, rb.experiment
                ));
            } else if ra.spec != rb.spec {
                out.push(format!(
                    "{names} are runs of experiment `{}` from different spec files",
                    ra.experiment
                ));
            }
            let (ta, tb) = (ca.and_then(|c| c.task.as_deref()), cb.and_then(|c| c.task.as_deref()));
            if let (Some(ta), Some(tb)) = (ta, tb) {
                if ta != tb {
                    out.push(format!("{names} are runs of different tasks (`{ta}` and `{tb}`)"));
                }
            }
            if (&ra.bank, ra.bank_seed) != (&rb.bank, rb.bank_seed) {
                out.push(format!(
                    "{names} heard different echo banks ({} seed {} and {} seed {})",
                    ra.bank, ra.bank_seed, rb.bank, rb.bank_seed
                ));
            }
        }
        (None, None) => {}
        _ => out.push(format!(
            "only one of {names} has a run label brooks can rebuild: what was flown cannot be compared"
        )),
    }
    let (aa, ab) = (
        ca.and_then(|c| c.rebuilt.arena.as_ref()),
        cb.and_then(|c| c.rebuilt.arena.as_ref()),
    );
    if let (Some(aa), Some(ab)) = (aa, ab) {
        if aa != ab {
            out.push(format!("{names} fly in different arenas"));
        }
    }
    if a.first_loops != b.first_loops {
        let set = |l: &[String]| l.iter().cloned().collect::<BTreeSet<_>>();
        if set(&a.first_loops) == set(&b.first_loops) {
            out.push(format!(
                "{names} list their loops in another order ({} and {}); they are matched by name",
                a.first_loops.join(", "),
                b.first_loops.join(", ")
            ));
        } else {
            out.push(format!(
                "{names} fly different loops ({} and {}); loops are matched by name",
                a.first_loops.join(", "),
                b.first_loops.join(", ")
            ));
        }
    }
    let seeds_of_b: std::collections::HashMap<u64, u64> =
        b.episodes.iter().map(|e| (e.summary.episode, e.summary.seed)).collect();
    let shared: Vec<(u64, u64, u64)> = a
        .episodes
        .iter()
        .filter_map(|ea| {
            let sb = seeds_of_b.get(&ea.summary.episode)?;
            Some((ea.summary.episode, ea.summary.seed, *sb))
        })
        .collect();
    let differing: Vec<&(u64, u64, u64)> = shared.iter().filter(|(_, sa, sb)| sa != sb).collect();
    if let Some((k, sa, sb)) = differing.first() {
        out.push(format!(
            "{names} flew {} of their {} shared episodes from different seeds (episode {k}: {sa} and {sb}): the same episode is not the same flight",
            differing.len(),
            shared.len()
        ));
    }
    out
}
