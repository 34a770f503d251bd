//! The command line: the clap definitions of every subcommand and the code that runs each one
//! with the library. It belongs to the binary, not the library, and reports errors with
//! `anyhow`.
//!
//! Each subcommand has its file, with its arguments and its `run`-like function; argument
//! pieces that several share live in `args`, and no subcommand imports from another.

pub(crate) mod args;
pub(crate) mod backup;
pub(crate) mod bench;
pub(crate) mod experiment;
pub(crate) mod plan;
pub(crate) mod plot;
pub(crate) mod render;
pub(crate) mod scale;
pub(crate) mod serve;

use clap::{Parser, Subcommand};

#[derive(Debug, Parser)]
#[command(
    name = "gaswarm",
    version,
    about = "Full-coverage path planning for UAV swarms"
)]
pub(crate) struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

/// Parsed once per run, so the sizes of its variants do not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Subcommand)]
pub(crate) enum Command {
    /// Plan a mission on a map file and print the plan JSON on stdout.
    Plan(plan::PlanArgs),
    /// Export a plan JSON (as printed by `plan`) for ground stations and maps, without planning.
    Export(plan::ExportCommandArgs),
    /// Run a grid of (map, UAVs, population, generations) experiments and write Markdown and CSV.
    Experiment(experiment::ExperimentArgs),
    /// Plan random fields of growing size and UAV count; report gaps, time and memory.
    Scale(scale::ScaleArgs),
    /// Measure fitness evaluations per second and the paper's largest setting.
    Bench(bench::BenchArgs),
    /// Run the planning service: the HTTP API, the job store and the worker pool.
    Serve(serve::ServeArgs),
    /// Ask a running server's /healthz; exit 0 when it answers 200 (for container health checks).
    Healthcheck(serve::HealthcheckArgs),
    /// Copy a data dir's job store into a file with SQLite's online backup, while it serves.
    Backup(backup::BackupArgs),
}
