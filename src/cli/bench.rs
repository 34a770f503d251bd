//! `gaswarm bench`: fitness evaluations per second on map 6 with 4 UAVs, on one thread and
//! on all, and the time of the paper's largest setting (population 5000, 500 generations).

use std::sync::atomic::AtomicBool;
use std::time::Instant;

use anyhow::Result;
use clap::Args;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use gaswarm::maps::builtin;
use gaswarm::plan::ga::{Scratch, Simulator};
use gaswarm::plan::{Bounds, GaConfig, GaParameters, Mission, plan_paper};

#[derive(Debug, Args)]
pub(crate) struct BenchArgs {
    /// Seconds to spend on each evaluations-per-second measurement.
    #[arg(long, default_value_t = 3.0)]
    pub seconds: f64,
    /// Runs of the paper's largest setting to time.
    #[arg(long, default_value_t = 3)]
    pub runs: u64,
}

pub(crate) fn run(args: &BenchArgs) -> Result<()> {
    let grid = builtin("map6").expect("map6 is built in").grid()?;
    let mission = Mission::new(grid, 4, &[])?;
    let sim = Simulator::new(&mission, 2 * Bounds::new(&mission).count);
    let table = sim.table();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let genomes: Vec<Vec<u8>> = (0..4096)
        .map(|_| {
            (0..sim.genome_len())
                .map(|gene| match table.n_moves(gene % table.n_free()) {
                    0 => 0,
                    n => rng.random_range(0..n),
                })
                .collect()
        })
        .collect();
    println!(
        "gaswarm bench: map6, 4 UAVs, {} threads available",
        rayon::current_num_threads()
    );

    let single = evals_per_second(
        args.seconds,
        |round| {
            let mut scratch = Scratch::default();
            genomes
                .iter()
                .map(|g| u64::from(sim.fitness(g, &mut scratch)) + round)
                .sum::<u64>()
        },
        genomes.len(),
    );
    println!("fitness evaluations/s, 1 thread:   {single:>12.0}");
    let all = evals_per_second(
        args.seconds,
        |round| {
            genomes
                .par_iter()
                .map_init(Scratch::default, |scratch, g| {
                    u64::from(sim.fitness(g, scratch)) + round
                })
                .sum::<u64>()
        },
        genomes.len(),
    );
    println!(
        "fitness evaluations/s, {} threads: {all:>12.0}",
        rayon::current_num_threads()
    );

    let cancel = AtomicBool::new(false);
    let plain = GaParameters {
        repair: false,
        local_search: false,
        stagnation: 0,
        ..GaParameters::default()
    };
    // The default operators usually stop early at the optimum; plain operators (no repair,
    // no local search, no restarts) run all 500 generations, which times the whole setting.
    let settings = (0..args.runs)
        .map(|run| {
            (
                "default operators",
                GaParameters {
                    seed: 1 + run,
                    ..GaParameters::default()
                },
            )
        })
        .chain(std::iter::once(("plain operators", plain)));
    for (label, config) in settings {
        let config = GaConfig::new(GaParameters {
            population: 5000,
            generations: 500,
            ..config
        })?;
        let started = Instant::now();
        let plan = plan_paper(&mission, &config, &cancel, |_| {});
        let seconds = started.elapsed().as_secs_f64();
        println!(
            "population 5000 x 500 generations, {label}, seed {}: {seconds:.2} s, \
             {} generations, {} evaluations ({:.0}/s), epochs {} (covered {}), stop {:?}",
            config.seed(),
            plan.stats.generations,
            plan.stats.evaluations,
            plan.stats.evaluations as f64 / seconds,
            plan.epochs,
            plan.covered,
            plan.stats.stop,
        );
    }
    Ok(())
}

/// Repeats `round` (which evaluates `per_round` genomes) for about `seconds`.
fn evals_per_second(seconds: f64, round: impl Fn(u64) -> u64, per_round: usize) -> f64 {
    let started = Instant::now();
    let mut rounds = 0u64;
    let mut sink = 0u64;
    while started.elapsed().as_secs_f64() < seconds {
        sink = sink.wrapping_add(round(rounds));
        rounds += 1;
    }
    std::hint::black_box(sink);
    (rounds as usize * per_round) as f64 / started.elapsed().as_secs_f64()
}
