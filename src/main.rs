//! The gaswarm binary: glue. `cli` parses the arguments and each subcommand calls the
//! library; errors are reported with `anyhow` and exit with status 1.

mod cli;

use clap::Parser;

use cli::{Cli, Command};

fn main() -> anyhow::Result<()> {
    match Cli::parse().command {
        Command::Plan(args) => cli::plan::plan(&args),
        Command::Export(args) => cli::plan::export(&args),
        Command::Experiment(args) => cli::experiment::run(&args),
        Command::Scale(args) => cli::scale::run(&args),
        Command::Bench(args) => cli::bench::run(&args),
        Command::Serve(args) => cli::serve::serve(&args),
        Command::Healthcheck(args) => cli::serve::healthcheck(&args),
        Command::Backup(args) => cli::backup::run(&args),
    }
}
