//! The paper planner: the movement-map GA (`ga`) run to its end, its best genome simulated
//! into trajectories and served as a [`Plan`].
//!
//! It knows nothing of territories or routes (that is `revisit`). No I/O here.

use std::sync::atomic::AtomicBool;

use super::ga::{Engine, GaConfig};
use super::model::{Mission, Plan, PlanOptions, PlanStats, Planner, Progress, Stop, Trajectory};

/// Plans a mission with the paper's GA.
///
/// `cancel` stops the run within one simulation's work (the plan is then the best of the
/// last complete generation); `progress` is called once per generation.
pub fn plan_paper(
    mission: &Mission,
    config: &GaConfig,
    cancel: &AtomicBool,
    progress: impl FnMut(&Progress),
) -> Plan {
    let stop = Stop::new(cancel);
    let engine = Engine::new(mission, config, stop);
    let bounds = engine.bounds();
    let sim = engine.simulator().clone();
    let run = engine.run(stop, progress);
    let (outcome, cells, unvisited) = sim.trajectories(&run.best_genes);
    let covered = outcome.covered();
    let note = (!covered).then(|| {
        format!(
            "{} free cells are left unvisited: under the paper's rules no UAV may re-enter a \
             cell it has visited, so dead ends and corners can trap UAVs; try more UAVs, \
             more generations, or a planner that allows revisits",
            unvisited.len()
        )
    });
    Plan {
        planner: Planner::Paper,
        covered,
        epochs: outcome.epochs,
        bounds,
        unvisited,
        n_free: mission.grid().n_free(),
        trajectories: cells
            .into_iter()
            .enumerate()
            .map(|(uav, cells)| Trajectory {
                uav,
                cells,
                sorties: Vec::new(),
            })
            .collect(),
        options: PlanOptions::default(),
        stats: PlanStats {
            generations: run.generations,
            best_generation: run.best_generation,
            evaluations: run.evaluations,
            seed: config.seed(),
            stop: run.stop,
        },
        note,
    }
}
