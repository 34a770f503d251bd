//! `gaswarm backup`: a consistent copy of a data dir's job store, taken while a server runs.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

#[derive(Debug, Args)]
pub(crate) struct BackupArgs {
    /// The data dir of the store to copy (a running server's too).
    #[arg(long, env = "GASWARM_DATA_DIR", default_value = gaswarm::config::DEFAULT_DATA_DIR)]
    pub data_dir: PathBuf,
    /// The file to write (must not exist); restore by stopping the server and putting it in
    /// place of the data dir's gaswarm.db.
    pub target: PathBuf,
}

pub(crate) fn run(args: &BackupArgs) -> Result<()> {
    let jobs = gaswarm::jobs::backup(&args.data_dir, &args.target).with_context(|| {
        format!(
            "cannot back up {} into {}",
            args.data_dir.display(),
            args.target.display()
        )
    })?;
    println!(
        "backed up {jobs} jobs from {} into {} (checked)",
        args.data_dir.display(),
        args.target.display()
    );
    Ok(())
}
