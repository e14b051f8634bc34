//! The vector environment's threads: the caller and one worker per further core, each owning
//! a fixed run of environments for the environment's whole life, so that an environment is
//! stepped on the same thread every time and its buffers stay in that core's caches.
//!
//! Written by hand rather than on rayon: its pool parks idle threads in the kernel and, on
//! this project's 2-core machine, waking them cost about 90 µs a call (as much as a step),
//! while work stealing moved environments between cores (two environments on two cores ran
//! 1.1× one). Here a worker spins for [`SPIN`] after each command before it parks, which
//! covers the gap between two steps of a training loop (unless there are more threads than
//! cores: then spinning would take a core from a thread with work); the caller steps the
//! first run itself.

use std::ops::Range;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How long an idle worker spins before it parks.
const SPIN: Duration = Duration::from_millis(2);

/// What each run of environments is told to do; every member reads its own range of it.
pub trait Job<T>: Send + Sync {
    fn run(&self, member: &mut T, range: Range<usize>) -> Result<(), String>;
}

/// One posted job, for one worker.
struct Mailbox<T> {
    /// Jobs posted and jobs finished: the worker works while they differ.
    posted: AtomicU64,
    finished: AtomicU64,
    job: Mutex<Option<Arc<dyn Job<T>>>>,
    result: Mutex<Result<(), String>>,
    stop: AtomicBool,
}

struct Worker<T> {
    mailbox: Arc<Mailbox<T>>,
    thread: Option<JoinHandle<()>>,
}

/// Members (runs of environments) and the threads that own them.
pub struct Crew<T: Send + 'static> {
    members: Vec<Arc<Mutex<T>>>,
    ranges: Vec<Range<usize>>,
    workers: Vec<Worker<T>>,
}

impl<T: Send + 'static> Crew<T> {
    /// `members[0]` is stepped by the caller, each other by a worker of its own.
    pub fn new(members: Vec<(T, Range<usize>)>) -> std::io::Result<Self> {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let spin = members.len() <= cores;
        let (members, ranges): (Vec<_>, Vec<_>) =
            members.into_iter().map(|(m, r)| (Arc::new(Mutex::new(m)), r)).unzip();
        // Workers join the crew as they start, so that its Drop stops them if one cannot.
        let mut crew = Self {
            members,
            ranges,
            workers: Vec::new(),
        };
        for i in 1..crew.members.len() {
            let mailbox = Arc::new(Mailbox {
                posted: AtomicU64::new(0),
                finished: AtomicU64::new(0),
                job: Mutex::new(None),
                result: Mutex::new(Ok(())),
                stop: AtomicBool::new(false),
            });
            let (m, member, range) = (mailbox.clone(), crew.members[i].clone(), crew.ranges[i].clone());
            let thread = std::thread::Builder::new()
                .name(format!("brooks-vector-{i}"))
                .spawn(move || work(&m, &member, range, spin))?;
            crew.workers.push(Worker {
                mailbox,
                thread: Some(thread),
            });
        }
        Ok(crew)
    }

    /// Run `job` on every member, each on its own thread; the first error, if any. One run
    /// at a time (`&mut self`): a worker's mailbox holds one job.
    pub fn run(&mut self, job: Arc<dyn Job<T>>) -> Result<(), String> {
        for w in &self.workers {
            *lock(&w.mailbox.job)? = Some(job.clone());
            w.mailbox.posted.fetch_add(1, Ordering::Release);
            if let Some(t) = &w.thread {
                t.thread().unpark();
            }
        }
        let mut result = {
            let mut first = lock(&self.members[0])?;
            catch_unwind(AssertUnwindSafe(|| job.run(&mut first, self.ranges[0].clone())))
                .unwrap_or_else(|panic| Err(panicked(panic)))
        };
        for w in &self.workers {
            let posted = w.mailbox.posted.load(Ordering::Acquire);
            let started = Instant::now();
            while w.mailbox.finished.load(Ordering::Acquire) != posted {
                if started.elapsed() < SPIN {
                    std::hint::spin_loop();
                } else if w.thread.as_ref().is_none_or(|t| t.is_finished()) {
                    return Err("a worker thread of the vector environment is gone".into());
                } else {
                    std::thread::yield_now();
                }
            }
            let theirs = std::mem::replace(&mut *lock(&w.mailbox.result)?, Ok(()));
            result = result.and(theirs);
        }
        result
    }

    /// The members, in order, locked (no worker holds one between runs).
    pub fn members(&self) -> Result<Vec<MutexGuard<'_, T>>, String> {
        self.members.iter().map(|m| lock(m)).collect()
    }
}

impl<T: Send + 'static> Drop for Crew<T> {
    fn drop(&mut self) {
        for w in &mut self.workers {
            w.mailbox.stop.store(true, Ordering::Release);
            if let Some(t) = w.thread.take() {
                t.thread().unpark();
                let _ = t.join();
            }
        }
    }
}

fn lock<T: ?Sized>(m: &Mutex<T>) -> Result<MutexGuard<'_, T>, String> {
    m.lock()
        .map_err(|_| "the vector environment's state was left broken by an internal error".to_string())
}

/// A panic of an environment as an error, with the panic's message.
fn panicked(payload: Box<dyn std::any::Any + Send>) -> String {
    format!(
        "internal error in Brooks in a vector environment (a bug, please report it): {}",
        crate::errors::panic_reason(&*payload)
    )
}

/// A worker: wait for a job (spinning if `spin`, then parked), run it on its member, report.
fn work<T>(mailbox: &Mailbox<T>, member: &Mutex<T>, range: Range<usize>, spin: bool) {
    let mut seen = 0;
    loop {
        let idle = Instant::now();
        loop {
            if mailbox.stop.load(Ordering::Acquire) {
                return;
            }
            if mailbox.posted.load(Ordering::Acquire) != seen {
                break;
            }
            if spin && idle.elapsed() < SPIN {
                std::hint::spin_loop();
            } else {
                std::thread::park_timeout(Duration::from_millis(50));
            }
        }
        seen = mailbox.posted.load(Ordering::Acquire);
        let job = lock(&mailbox.job).ok().and_then(|j| j.clone());
        let result = match (job, lock(member)) {
            (Some(job), Ok(mut m)) => catch_unwind(AssertUnwindSafe(|| job.run(&mut m, range.clone())))
                .unwrap_or_else(|panic| Err(panicked(panic))),
            (_, Err(e)) => Err(e),
            (None, _) => Ok(()),
        };
        if let Ok(mut slot) = lock(&mailbox.result) {
            *slot = result;
        }
        mailbox.finished.store(seen, Ordering::Release);
    }
}
