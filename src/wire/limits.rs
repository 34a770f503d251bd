//! The service's work limits, checked on a valid request before it is queued.

use super::field::{FieldPath, InputError};
use super::request::PlanInput;
use crate::field::suggested_cell_size;
use crate::plan::{Grid, Planner};

/// The service's work limits, checked on a valid request before it is queued (the CLI
/// does not use them). Each refusal names the field and the `gaswarm serve` flag that sets
/// the limit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Largest map height and width, in cells (`--max-map-side`).
    pub max_side: usize,
    /// Most free cells of a map (`--max-free-cells`).
    pub max_free_cells: usize,
    /// Most UAVs (`--max-uavs`).
    pub max_uavs: usize,
    /// Largest GA population (`--max-population`), paper planner.
    pub max_population: usize,
    /// Most GA generations (`--max-generations`), paper planner.
    pub max_generations: u32,
    /// Largest population x generations x free cells (`--max-evaluations`), paper planner
    /// and the revisit planner's decoder GA. The paper planner's memetic step spends at most
    /// a generation's worth of simulations per new best, so it stays within a small factor
    /// of this figure.
    pub max_evaluations: u64,
    /// Most restarts of the revisit planner (`--max-revisit-restarts`).
    pub max_restarts: u32,
    /// Largest local-search budget per restart of the revisit planner, in route evaluations
    /// (`--max-revisit-budget`).
    pub max_budget: u64,
    /// Largest estimated peak memory of one job, in bytes (`--max-job-memory`, in MiB); see
    /// [`memory_estimate`].
    pub max_job_memory: u64,
    /// Longest search time budget a mission may ask for (`time_limit_s`,
    /// `--max-time-limit`).
    pub max_time_limit: std::time::Duration,
}

/// One mebibyte.
pub const MIB: u64 = 1 << 20;

/// What a job needs besides its mission's arrays: the process's share, the request.
const BASE_BYTES: u64 = 16 * MIB;

/// The timed lower bound's flow network per (UAV, free cell) pair: two edges of 16 bytes
/// with their adjacency entries, and the pair's distance in its cell group.
const TIMED_BYTES_PER_PAIR: u64 = 64;

/// The estimated peak memory of planning `input`, in bytes, from the sizes of the arrays the
/// planners hold, calibrated on measured peaks (`VmHWM` of `gaswarm plan`, docs/reliability.md):
/// - every planner: the grid and free-cell graph (64 bytes a cell) and the plan it returns
///   and serves (64 bytes a free cell);
/// - the paper planner: the larger of the lower bounds' per-(UAV, free cell) arrays (12 bytes
///   a pair up to 2^24 pairs, then 4) and two generations of genomes, one byte a pair each,
///   with a tenth more for the memetic step and the simulators;
/// - the revisit and greedy planners: 32 bytes a pair (distances from every start, the
///   bounds, territories and timed routes) and per free cell 128 bytes for the up to four
///   restarts of a round that run at once; on maps small enough for the decoder GA, its two
///   generations of genomes too; on fields of up to 4,096 free cells, the free-cell graph's
///   distance rows (2 bytes a pair of free cells, 32 a free cell); with sorties, the store of
///   petal wedges (16 MiB, counted as 24 for its map's and the allocator's slack) and the
///   petals' tree ranks (4 bytes a pair);
/// - on missions of up to 2^18 pairs, the timed bound's flow network (64 bytes a pair).
pub fn memory_estimate(input: &PlanInput) -> u64 {
    let grid = input.mission.grid();
    let n_cells = (grid.height() * grid.width()) as u64;
    let n_free = grid.n_free() as u64;
    let pairs = n_free.saturating_mul(input.mission.n_uavs() as u64);
    let bounds = if pairs <= 1 << 24 {
        12 * pairs
    } else {
        4 * pairs
    };
    let genomes = |population: usize| (population as u64).saturating_mul(pairs) * 22 / 10;
    let planner = match input.settings.planner() {
        Planner::Paper => bounds.max(genomes(input.settings.ga().parameters().population)),
        planner => {
            let revisit = input.settings.revisit().parameters();
            let decoder =
                if planner == Planner::Revisit && grid.n_free() <= revisit.decoder_max_cells {
                    genomes(revisit.decoder_population)
                } else {
                    0
                };
            // The free-cell graph's distance rows, on fields small enough for them.
            let rows = if grid.n_free() <= crate::plan::model::graph::ROW_CELLS {
                2 * n_free * n_free + 32 * n_free
            } else {
                0
            };
            // With sorties, the petals' wedges (and the room the store's map and the
            // allocator keep beside them) and each UAV's tree ranks.
            let wedges = if input.settings.options().sorties().is_some() {
                crate::plan::WEDGE_BYTES as u64 * 3 / 2 + 4 * pairs
            } else {
                0
            };
            (32 * pairs + 128 * n_free)
                .saturating_add(decoder)
                .saturating_add(rows + wedges)
        }
    };
    // The timed bound's flow network, on missions small enough for it.
    let timed = if pairs <= crate::plan::model::bounds::TIMED_MAX_PAIRS as u64 {
        TIMED_BYTES_PER_PAIR * pairs
    } else {
        0
    };
    BASE_BYTES
        .saturating_add(64 * n_cells + 64 * n_free)
        .saturating_add(planner)
        .saturating_add(timed)
}

impl Default for Limits {
    fn default() -> Limits {
        Limits {
            max_side: crate::plan::grid::MAX_SIDE,
            max_free_cells: 250_000,
            max_uavs: crate::plan::mission::MAX_UAVS,
            max_population: 10_000,
            max_generations: 1_000_000,
            max_evaluations: 100_000_000_000,
            max_restarts: 256,
            max_budget: 100_000,
            max_job_memory: 1024 * MIB,
            max_time_limit: std::time::Duration::from_secs(3600),
        }
    }
}

impl Limits {
    /// Checks a grid's size; `cell_size_m` is the cell size of a grid derived from a field,
    /// for which a refusal names the cell size that would fit.
    ///
    /// # Errors
    /// An [`InputError`] at `map` (or `field.cell_size_m`) naming the limit's flag.
    pub fn check_grid(&self, grid: &Grid, cell_size_m: Option<f64>) -> Result<(), InputError> {
        let (path, what) = match cell_size_m {
            Some(_) => (
                FieldPath::new("field").key("cell_size_m"),
                "the field's grid",
            ),
            None => (FieldPath::new("map"), "the map"),
        };
        let suggestion = |factor: f64| match cell_size_m {
            Some(size) => format!(
                "; a field.cell_size_m of {} or more would fit",
                suggested_cell_size(size, factor)
            ),
            None => String::new(),
        };
        if grid.height() > self.max_side || grid.width() > self.max_side {
            let longest = grid.height().max(grid.width()) as f64;
            return Err(InputError::at(
                path,
                format!(
                    "{what} is {} x {} cells{}; this server takes at most {} x {} \
                     (--max-map-side){}",
                    grid.height(),
                    grid.width(),
                    match cell_size_m {
                        Some(_) => format!(" ({} cells)", grid.height() * grid.width()),
                        None => String::new(),
                    },
                    self.max_side,
                    self.max_side,
                    suggestion(longest / self.max_side as f64 * 1.01)
                ),
            ));
        }
        if grid.n_free() > self.max_free_cells {
            let factor = (grid.n_free() as f64 / self.max_free_cells as f64).sqrt() * 1.02;
            return Err(InputError::at(
                path,
                format!(
                    "{what} has {} free cells; this server takes at most {} \
                     (--max-free-cells){}",
                    grid.n_free(),
                    self.max_free_cells,
                    suggestion(factor)
                ),
            ));
        }
        Ok(())
    }

    /// Checks a validated request against the limits.
    ///
    /// # Errors
    /// An [`InputError`] naming the field and the limit's flag.
    pub fn check(&self, input: &PlanInput) -> Result<(), InputError> {
        let grid = input.mission.grid();
        let cell_size_m = input
            .field
            .as_ref()
            .and(input.geo.as_ref())
            .map(|geo| geo.cell_size_m());
        self.check_grid(grid, cell_size_m)?;
        if input.mission.n_uavs() > self.max_uavs {
            return Err(InputError::at(
                FieldPath::new("uavs"),
                format!(
                    "{} UAVs; this server takes at most {} (--max-uavs)",
                    input.mission.n_uavs(),
                    self.max_uavs
                ),
            ));
        }
        if let Some(limit) = input.time_limit
            && limit > self.max_time_limit
        {
            return Err(InputError::at(
                FieldPath::new("time_limit_s"),
                format!(
                    "{} s; this server takes at most {} s (--max-time-limit)",
                    limit.as_secs_f64(),
                    self.max_time_limit.as_secs_f64()
                ),
            ));
        }
        let memory = memory_estimate(input);
        if memory > self.max_job_memory {
            // The genomes are the paper planner's own choice; otherwise the UAVs times the
            // free cells decide.
            let field = match input.settings.planner() {
                Planner::Paper if input.settings.ga().parameters().population > 4 => {
                    FieldPath::new("ga").key("population")
                }
                _ => FieldPath::new("uavs"),
            };
            return Err(InputError::at(
                field,
                format!(
                    "the job would need about {} MiB of memory; this server takes at most {} MiB \
                     a job (--max-job-memory): use fewer UAVs, a smaller map or, for the paper \
                     planner, a smaller population",
                    memory.div_ceil(MIB),
                    self.max_job_memory / MIB
                ),
            ));
        }
        if input.settings.planner() == Planner::Paper {
            let ga = input.settings.ga().parameters();
            return self.check_ga("ga", ga.population, ga.generations, grid.n_free());
        }
        let revisit = input.settings.revisit().parameters();
        if revisit.restarts > self.max_restarts {
            return Err(InputError::at(
                FieldPath::new("revisit").key("restarts"),
                format!(
                    "{}; this server takes at most {} (--max-revisit-restarts)",
                    revisit.restarts, self.max_restarts
                ),
            ));
        }
        if revisit.budget > self.max_budget {
            return Err(InputError::at(
                FieldPath::new("revisit").key("budget"),
                format!(
                    "{}; this server takes at most {} (--max-revisit-budget)",
                    revisit.budget, self.max_budget
                ),
            ));
        }
        // The decoder GA runs on small maps only; there it is a GA like the paper's.
        if input.settings.planner() == Planner::Revisit
            && grid.n_free() <= revisit.decoder_max_cells
        {
            return self.check_ga(
                "revisit",
                revisit.decoder_population,
                revisit.decoder_generations,
                grid.n_free(),
            );
        }
        Ok(())
    }

    /// Checks a GA's population, generations and evaluations; `object` is the request's
    /// object that holds them (`ga`, or `revisit` for the decoder GA).
    fn check_ga(
        &self,
        object: &'static str,
        population: usize,
        generations: u32,
        n_free: usize,
    ) -> Result<(), InputError> {
        if population > self.max_population {
            return Err(InputError::at(
                FieldPath::new(object).key("population"),
                format!(
                    "{population}; this server takes at most {} (--max-population)",
                    self.max_population
                ),
            ));
        }
        if generations > self.max_generations {
            return Err(InputError::at(
                FieldPath::new(object).key("generations"),
                format!(
                    "{generations}; this server takes at most {} (--max-generations)",
                    self.max_generations
                ),
            ));
        }
        let evaluations = (population as u64)
            .saturating_mul(u64::from(generations))
            .saturating_mul(n_free as u64);
        if evaluations > self.max_evaluations {
            return Err(InputError::at(
                FieldPath::new(object).key("generations"),
                format!(
                    "population x generations x free cells is {evaluations}; \
                     this server takes at most {} (--max-evaluations)",
                    self.max_evaluations
                ),
            ));
        }
        Ok(())
    }
}
