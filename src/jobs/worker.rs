//! The tokio ↔ rayon bridge: runs a planner on the worker pools, never on tokio's threads.
//!
//! The `--workers` threads are split into one rayon pool per job slot, and a slot runs one
//! job at a time: the job is handed to its slot's pool with `rayon::ThreadPool::spawn`, and
//! the planner's own `par_iter` stays inside that pool. One pool per running job matters: a
//! rayon thread that waits inside a `par_iter` join may pick up any job injected into its
//! pool, so two long jobs sharing one pool could nest, the outer one frozen until the inner
//! one ends. Progress goes out
//! through the job's [`Live`](super::Live) state (a `watch` channel, safe to send from any
//! thread); a stop (a user's cancel, the job's wall-time limit, a shutdown) comes in through
//! its `AtomicBool`, which every long loop of the planner checks (`plan::Stop`); the outcome comes back over a `oneshot`. A panic in a planner is caught here
//! and fails that job alone: rayon would otherwise abort the whole process.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex};
use std::time::Instant;

use tokio::sync::oneshot;
use tracing::Span;

use crate::plan::{Plan, Progress, solve};
use crate::wire::PlanInput;

/// Plans a validated mission with the planner it names. Every job goes through here; the
/// settings were proven valid when the request was parsed, so planning cannot refuse them.
fn run_planner(input: &PlanInput, cancel: &AtomicBool, progress: impl FnMut(&Progress)) -> Plan {
    solve(&input.mission, &input.settings, cancel, progress)
}

/// How a run on the pool ended.
#[derive(Debug)]
pub(crate) enum Outcome {
    /// A plan: complete, or the best so far when the run was stopped. `elapsed_ms` is the
    /// run's time on the pool; `best_ms` the time from its start to the first progress
    /// report of its best fitness (the core has no clock: the worker times its reports).
    Planned {
        plan: Box<Plan>,
        elapsed_ms: u64,
        best_ms: u64,
    },
    /// The planner panicked; the message of the panic.
    Panicked(String),
}

/// The rayon pools that run every planner: one per job slot.
#[derive(Clone)]
pub(crate) struct WorkerPool {
    pools: Arc<Vec<rayon::ThreadPool>>,
    /// Slots not running a job. A `std` mutex: a push or a pop, never across an `.await`.
    free: Arc<Mutex<Vec<usize>>>,
}

impl WorkerPool {
    /// `threads` named threads (at least one per slot) in `slots` pools (at least one).
    ///
    /// # Errors
    /// When the operating system refuses the threads.
    pub(crate) fn new(
        threads: usize,
        slots: usize,
    ) -> Result<WorkerPool, rayon::ThreadPoolBuildError> {
        let slots = slots.clamp(1, threads.max(1));
        let threads = threads.max(slots);
        let pools = (0..slots)
            .map(|slot| {
                // Spread the threads: the first `threads % slots` pools get one more.
                let size = threads / slots + usize::from(slot < threads % slots);
                rayon::ThreadPoolBuilder::new()
                    .num_threads(size)
                    .thread_name(move |idx| format!("gaswarm-worker-{slot}-{idx}"))
                    .start_handler(|_| lower_priority())
                    .build()
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(WorkerPool {
            pools: Arc::new(pools),
            free: Arc::new(Mutex::new((0..slots).rev().collect())),
        })
    }

    /// Jobs that can run at once.
    pub(crate) fn slots(&self) -> usize {
        self.pools.len()
    }

    /// Starts `input` on a free slot's pool; the receiver yields the outcome. `span` (the
    /// job's, with its id) is entered on the worker thread so the planner's log lines carry
    /// the job id.
    ///
    /// # Panics
    /// When no slot is free: callers hold one of [`WorkerPool::slots`] permits per job.
    pub(crate) fn spawn(
        &self,
        input: PlanInput,
        cancel: Arc<AtomicBool>,
        span: Span,
        mut progress: impl FnMut(&Progress) + Send + 'static,
    ) -> oneshot::Receiver<Outcome> {
        let (done, outcome) = oneshot::channel();
        let slot = self
            .free
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
            .pop()
            .expect("a free slot for every permit");
        let free = Arc::clone(&self.free);
        self.pools[slot].spawn(move || {
            let _entered = span.enter();
            let started = Instant::now();
            let millis =
                |since: Instant| u64::try_from(since.elapsed().as_millis()).unwrap_or(u64::MAX);
            // When the best fitness was first reported: each report carries the best so far,
            // so the time of the last report that changed it is the time to the best plan.
            let mut best_fitness = None;
            let mut best_ms = 0;
            let result = catch_unwind(AssertUnwindSafe(|| {
                run_planner(&input, &cancel, |p| {
                    if best_fitness != Some(p.best_fitness) {
                        best_fitness = Some(p.best_fitness);
                        best_ms = millis(started);
                    }
                    progress(p)
                })
            }));
            let outcome = match result {
                Ok(plan) => Outcome::Planned {
                    plan: Box::new(plan),
                    elapsed_ms: millis(started),
                    best_ms,
                },
                Err(panic) => Outcome::Panicked(panic_message(panic.as_ref())),
            };
            free.lock()
                .unwrap_or_else(|poisoned| poisoned.into_inner())
                .push(slot);
            // The receiver is gone only if the server stopped waiting (shutdown past its
            // grace): nothing is left to tell.
            let _ = done.send(outcome);
        });
        outcome
    }
}

/// Lowers the calling worker thread's scheduling priority (nice 10), so the HTTP threads win
/// the CPU whenever they have work: the API stays responsive while every worker is busy.
/// Best effort: a refusal leaves the priority as it was.
// The crate denies unsafe code; this is its one use: a libc call with no safe wrapper in the
// dependencies, with no memory-safety preconditions.
#[allow(unsafe_code)]
fn lower_priority() {
    #[cfg(target_os = "linux")]
    // SAFETY: setpriority has no memory-safety preconditions; on Linux, PRIO_PROCESS with
    // id 0 names the calling thread.
    unsafe {
        libc::setpriority(libc::PRIO_PROCESS, 0, 10);
    }
}

fn panic_message(panic: &(dyn std::any::Any + Send)) -> String {
    if let Some(text) = panic.downcast_ref::<&str>() {
        (*text).to_owned()
    } else if let Some(text) = panic.downcast_ref::<String>() {
        text.clone()
    } else {
        "a planner panicked".to_owned()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::CreateJobRequest;

    fn input(json: &str) -> PlanInput {
        serde_json::from_str::<CreateJobRequest>(json)
            .unwrap()
            .to_input()
            .unwrap()
    }

    #[test]
    fn a_cancelled_run_keeps_a_plan_and_a_panic_is_caught() {
        let runtime = tokio::runtime::Builder::new_current_thread()
            .build()
            .unwrap();
        let pool = WorkerPool::new(1, 1).unwrap();
        let mission = input(
            r#"{"map":{"rows":["....","....","...."]},"uavs":2,"ga":{"population":20,"generations":1000}}"#,
        );
        let cancel = Arc::new(AtomicBool::new(true));
        let outcome = runtime.block_on(pool.spawn(mission.clone(), cancel, Span::none(), |_| {}));
        match outcome.unwrap() {
            Outcome::Planned { plan, .. } => {
                assert_eq!(plan.stats.stop, crate::plan::StopReason::Cancelled);
                assert_eq!(plan.trajectories.len(), 2);
            }
            other => panic!("unexpected outcome {other:?}"),
        }
        let cancel = Arc::new(AtomicBool::new(false));
        let outcome = runtime.block_on(pool.spawn(mission, cancel, Span::none(), |_| {
            panic!("progress callback failed")
        }));
        match outcome.unwrap() {
            Outcome::Panicked(message) => assert_eq!(message, "progress callback failed"),
            other => panic!("unexpected outcome {other:?}"),
        }
    }
}
