//! The training environment's step allocates nothing once it is warm (issue: "allocation-free
//! per step"): a counting global allocator watches this thread through steps and resets.

mod common;

use brooks::{BatchSelectionEnv, BoxedBehavior, Environment, SeedTree, SelectionEnv};
use brooks_behaviors::{Approach, Avoid, EchoCueExtractor, EchoCues};
use brooks_worlds::cochlea::Cochlea;
use brooks_worlds::echo_vr::EchoVr;
use rand::Rng as _;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// The system allocator, counting the allocations of threads that asked to be watched.
struct Counting;

thread_local! {
    static WATCHED: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

fn note_allocation() {
    if WATCHED.with(Cell::get) {
        COUNT.with(|c| c.set(c.get() + 1));
    }
}

// SAFETY: every call is forwarded unchanged to the system allocator; the counting touches
// only two const-initialised thread-locals, which allocate nothing.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note_allocation();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note_allocation();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

#[test]
fn a_warm_training_env_step_allocates_nothing() {
    let spec = common::spec("foraging");
    // Every cell rendered first: the lazy bank allocates a cell the first time it is heard.
    common::bank().warm().unwrap();
    let loops: Vec<BoxedBehavior<EchoCues>> = vec![Box::new(Avoid), Box::new(Approach)];
    let world = common::echo_vr(&spec);
    let mut env = SelectionEnv::new(world, Cochlea::default(), EchoCueExtractor::default(), loops, 0.02).unwrap();
    let mut rng = SeedTree::new(4).rng();
    let mut episode = 0u64;
    env.reset(episode).unwrap();
    // Random actions; returns the resets it made.
    let mut run = |steps: usize, env: &mut SelectionEnv<EchoVr, Cochlea, EchoCueExtractor>| {
        let mut resets = 0;
        for _ in 0..steps {
            let action = rng.gen_range(0..2usize);
            let t = env.step(&action).unwrap();
            if t.terminated || t.truncated {
                episode += 1;
                resets += 1;
                env.reset(episode).unwrap();
            }
        }
        resets
    };
    // Warm-up: scratch buffers grow to their largest sizes.
    run(3000, &mut env);
    let (resets, allocations) = watched(|| run(3000, &mut env));
    assert!(resets > 0, "the watched steps include resets");
    assert_eq!(allocations, 0, "allocations in 3000 warm steps ({resets} resets)");
}

/// What `run` returns, and the allocations this thread made while it ran.
fn watched<T>(run: impl FnOnce() -> T) -> (T, usize) {
    COUNT.with(|c| c.set(0));
    WATCHED.with(|w| w.set(true));
    let out = run();
    WATCHED.with(|w| w.set(false));
    (out, COUNT.with(Cell::get))
}

#[test]
fn a_warm_batch_step_allocates_nothing() {
    let spec = common::spec("foraging");
    common::bank().warm().unwrap();
    // Five environments: a sensor call of four (one lane group with AVX-512, two with AVX2)
    // and one alone.
    let envs = (0..5)
        .map(|_| {
            let loops: Vec<BoxedBehavior<EchoCues>> = vec![Box::new(Avoid), Box::new(Approach)];
            let world = common::echo_vr(&spec);
            SelectionEnv::new(world, Cochlea::default(), EchoCueExtractor::default(), loops, 0.02).unwrap()
        })
        .collect();
    let mut batch = BatchSelectionEnv::new(envs, Cochlea::default()).unwrap();
    let mut episode = 0u64;
    for i in 0..batch.len() {
        batch.reset(i, episode).unwrap();
        episode += 1;
    }
    let mut rng = SeedTree::new(5).rng();
    let mut actions = [0usize; 5];
    let mut ended = [false; 5];
    let mut run = |steps: usize, batch: &mut BatchSelectionEnv<EchoVr, Cochlea, EchoCueExtractor>| {
        let mut resets = 0;
        for _ in 0..steps {
            actions.iter_mut().for_each(|a| *a = rng.gen_range(0..2usize));
            for (end, r) in ended.iter_mut().zip(batch.step(&actions).unwrap()) {
                *end = r.terminated || r.truncated;
            }
            for (i, end) in ended.iter().enumerate() {
                if *end {
                    batch.reset(i, episode).unwrap();
                    episode += 1;
                    resets += 1;
                }
            }
        }
        resets
    };
    run(1000, &mut batch);
    let (resets, allocations) = watched(|| run(1000, &mut batch));
    assert!(resets > 0, "the watched steps include resets");
    assert_eq!(allocations, 0, "allocations in 1000 warm batch steps ({resets} resets)");
}
