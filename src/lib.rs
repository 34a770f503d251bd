//! gaswarm: full-coverage path planning for UAV swarms on cell grids.
//!
//! `plan` is the pure planning core; `wire` is the JSON contract; the other modules are the
//! service around them. The command line (`src/main.rs` and `src/cli/`) belongs to the binary.

pub mod config;
pub mod export;
pub mod field;
pub mod flight;
pub mod geo;
pub mod http;
pub mod jobs;
pub mod maps;
pub mod plan;
pub mod server;
pub mod telemetry;
pub mod webhook;
pub mod wire;

/// Builds a rayon pool of `threads` workers (default: one per core).
///
/// # Errors
/// When the operating system refuses the threads.
pub fn pool(threads: Option<usize>) -> Result<rayon::ThreadPool, rayon::ThreadPoolBuildError> {
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(threads) = threads {
        builder = builder.num_threads(threads);
    }
    builder.build()
}
