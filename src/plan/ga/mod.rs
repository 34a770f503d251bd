//! The paper's genetic algorithm over movement-map genomes, and Algorithm 1 (`sim`), the
//! simulation that scores them. The paper planner runs it under the paper's rules; the
//! revisit planner runs the same engine under `Rules::Revisit` as its decoder GA.
//!
//! Genome: one byte per (UAV, free cell), UAV-major; the byte is the index of the move the
//! UAV makes from that cell among the cell's feasible moves (the paper's gene value in
//! [0, 1) times the number of moves, rounded down, stored already rounded).
//!
//! Operators (the paper leaves them open):
//! - selection: tournaments of `tournament_size`, the fittest wins, ties to the first drawn;
//! - crossover (with probability `crossover_rate`): for each UAV's movement map, the child
//!   takes parent A's map, parent B's map, or A's map with a band of consecutive free cells
//!   (in row-major order, so a band of map rows) from B, each with probability 1/3;
//! - mutation: the child is simulated once, and each gene it actually read on a UAV's path
//!   changes to another feasible move with probability `mutation_rate`; at least one does.
//!   Genes off the paths do not change the fitness, so mutating them would be wasted;
//! - elitism: the `elites` best individuals pass unchanged;
//! - restart (`stagnation`): after that many generations without a better best, every
//!   individual but the elites is drawn afresh;
//! - memetic step (`local_search`): each new best individual is hill-climbed, trying every
//!   other move of every gene on its paths and keeping the first change that lowers the
//!   fitness, until none does or its budget is spent: `population` simulations (about a
//!   generation's worth of work, so on large fields the step costs no more than the
//!   generation it follows and the work stays within a constant of what `--max-evaluations`
//!   counts), or `POLISH_WORK` genes' worth of simulations where that is more (small maps,
//!   where the climb is cheap and finds much of the plan's quality). Under the paper's
//!   rules, once no single move helps, the step searches whole walks of one UAV and then of
//!   two anew against the others' flights (`respond`), within node budgets;
//! - restart descent (paper's rules, with the memetic step): at each restart the fresh
//!   population's best is polished too, so that every restart is a descent of its own and
//!   not only fodder for the elites' offspring;
//!
//! Randomness: every child of generation `g` at index `i` draws from its own ChaCha8 stream
//! `(seed, g, i)`, so the run is the same on any number of threads. The only shared state
//! between children is the previous generation, read-only.
//!
//! No I/O here; parallelism comes from the caller's rayon pool through `par_iter`. The
//! engine knows missions, movement maps and bounds (`model`), never territories or routes.
//! `step` makes one generation; only `run` reports progress. The stop request ([`Stop`]) is
//! checked before every simulation of the initial population, of a generation and of the
//! memetic step's climb, and before each of its responses (one response is at most
//! `RESPONSE_NODES` nodes, milliseconds on the fields it runs on); a generation cut short
//! is dropped whole, so the population is always a complete generation and the best so far
//! is kept.

mod config;
mod respond;
pub(crate) mod sim;

pub use config::{ConfigError, GaConfig, GaParameters, MAX_GENERATIONS, MAX_POPULATION};
pub use sim::{Scratch, Simulator};

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::model::{Bounds, Mission, Progress, Rules, Stop, StopReason};
use sim::{NoRecord, Recorder, Repair};

/// The result of a run.
#[derive(Clone, Debug)]
pub(crate) struct GaRun {
    pub best_genes: Vec<u8>,
    /// Generations completed.
    pub generations: u32,
    /// The generation in which the final best fitness was first held.
    pub best_generation: u32,
    pub evaluations: u64,
    pub stop: StopReason,
}

#[derive(Clone, Debug)]
struct Individual {
    genes: Vec<u8>,
    fitness: u32,
    /// Tie-breaker of equal fitness (see [`sim::FlightOutcome::latency`]).
    latency: u32,
    /// Already hill-climbed: a local optimum of the memetic step.
    polished: bool,
}

impl Individual {
    /// The ranking key: the paper's fitness, ties broken by latency.
    fn key(&self) -> (u32, u32) {
        (self.fitness, self.latency)
    }
}

/// One GA run: [`Engine::step`] makes one generation, [`Engine::run`] drives it.
pub(crate) struct Engine {
    sim: Simulator,
    /// The parameters of a validated [`GaConfig`].
    config: GaParameters,
    bounds: Bounds,
    /// The run stops once its best covers the map in at most this many epochs: the lower
    /// bound, or more under a target gap.
    target_epochs: u32,
    population: Vec<Individual>,
    generation: u32,
    evaluations: u64,
    best_fitness: u32,
    best_generation: u32,
    /// The generation of the last restart (0 if none).
    last_restart: u32,
    /// A stop request cut the initial population, a generation or a memetic step short.
    stopped: bool,
    /// Search nodes the memetic step's responses may still expand in this run.
    response_nodes: u64,
}

/// Genomes' worth of genes a memetic step may always simulate, on maps small enough that
/// this is more than `population` simulations: 128 Mi genes. A simulation moves each UAV at
/// most twice per cell it owns on average, so this is at most about 2^28 moves (well under
/// a second) whatever the field; on small maps the climb usually ends well before it.
const POLISH_WORK: usize = 1 << 27;

/// Records the genes a simulation read: the (UAV, cell) pairs of the UAVs' paths.
struct ReadGenes<'b> {
    n_free: usize,
    genes: &'b mut Vec<u32>,
}

impl Recorder for ReadGenes<'_> {
    fn visit(&mut self, uav: usize, cell: usize) {
        self.genes.push((uav * self.n_free + cell) as u32);
    }
}

/// The repair of individual `index` (when `repair` is on), by index modulo 3: a third of the
/// population stops UAVs that have nothing new around them (`Repair::Fresh`), a third keeps
/// them flying (`Repair::Open`), and a third is not repaired; crossover mixes them.
fn repair_of(index: usize) -> Option<Repair> {
    match index % 3 {
        0 => Some(Repair::Fresh),
        1 => Some(Repair::Open),
        _ => None,
    }
}

/// The random stream of individual `index` in generation `generation`.
fn stream(seed: u64, generation: u32, index: usize) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream((u64::from(generation) << 32) | index as u64);
    rng
}

impl Engine {
    /// Builds and evaluates the initial population.
    pub(crate) fn new(mission: &Mission, config: &GaConfig, stop: Stop<'_>) -> Engine {
        Engine::with_rules(mission, config, Rules::Paper, stop)
    }

    /// Builds the initial population of a GA whose genomes decode under `rules`: the
    /// paper's Algorithm 1, or the revisit decoder (where repair does not apply: its
    /// decoder never traps a UAV). The revisit default epoch limit is 2 x the lower bound
    /// plus 8. A stop request keeps the individuals evaluated by then (at least the first).
    pub(crate) fn with_rules(
        mission: &Mission,
        config: &GaConfig,
        rules: Rules,
        stop: Stop<'_>,
    ) -> Engine {
        let bounds = Bounds::new(mission);
        let target_epochs = config.target_gap().target_epochs(bounds.lower);
        let config = config.parameters().clone();
        let default_epochs = match rules {
            Rules::Paper => 2 * bounds.count,
            Rules::Revisit => 2 * bounds.lower + 8,
        };
        let max_epochs = config.max_epochs.unwrap_or(default_epochs).max(1);
        let sim = Simulator::with_rules(mission, max_epochs, rules);
        let mut engine = Engine {
            sim,
            config,
            bounds,
            target_epochs,
            population: Vec::new(),
            generation: 0,
            evaluations: 0,
            best_fitness: u32::MAX,
            best_generation: 0,
            last_restart: 0,
            stopped: false,
            response_nodes: respond::RUN_NODES,
        };
        let population: Vec<Option<Individual>> = (0..engine.config.population)
            .into_par_iter()
            .map_init(Scratch::default, |scratch, index| {
                (index == 0 || !stop.requested()).then(|| {
                    let repair = repair_of(index);
                    let mut rng = stream(engine.config.seed, 0, index);
                    engine.random_individual(&mut rng, repair, scratch)
                })
            })
            .collect();
        engine.stopped = population.iter().any(Option::is_none);
        engine.population = population.into_iter().flatten().collect();
        engine.evaluations = engine.population.len() as u64;
        engine.after_generation(stop);
        engine
    }

    pub(crate) fn simulator(&self) -> &Simulator {
        &self.sim
    }

    pub(crate) fn bounds(&self) -> Bounds {
        self.bounds
    }

    pub(crate) fn progress(&self) -> Progress {
        Progress {
            generation: self.generation,
            generations: self.config.generations,
            best_fitness: self.best_fitness,
            evaluations: self.evaluations,
        }
    }

    /// Why the run may stop at its best individual, if it may: it covers the map in the
    /// lower bound of epochs, or within the target gap of it.
    pub(crate) fn reached_target(&self) -> Option<StopReason> {
        let covered = self.best_fitness <= self.sim.max_epochs();
        if covered && self.best_fitness <= self.bounds.lower {
            Some(StopReason::LowerBound)
        } else if covered && self.best_fitness <= self.target_epochs {
            Some(StopReason::TargetGap)
        } else {
            None
        }
    }

    fn random_individual(
        &self,
        rng: &mut ChaCha8Rng,
        repair: Option<Repair>,
        scratch: &mut Scratch,
    ) -> Individual {
        let mut genes = self.random_genes(rng);
        let (fitness, latency) = self.evaluate(&mut genes, repair, scratch);
        Individual {
            genes,
            fitness,
            latency,
            polished: false,
        }
    }

    fn random_genes(&self, rng: &mut ChaCha8Rng) -> Vec<u8> {
        let table = self.sim.table();
        let n_free = table.n_free();
        (0..self.sim.genome_len())
            .map(|gene| match table.n_moves(gene % n_free) {
                0 => 0,
                n_moves => rng.random_range(0..n_moves),
            })
            .collect()
    }

    /// Makes one generation: elites, then children bred in parallel, then the memetic step.
    /// A stop request drops the generation (the population stays the previous one) and
    /// marks the engine stopped.
    pub(crate) fn step(&mut self, stop: Stop<'_>) {
        let population_size = self.config.population;
        let mut order: Vec<usize> = (0..population_size).collect();
        order.sort_by_key(|&idx| (self.population[idx].key(), idx));
        let next_generation = self.generation + 1;
        let stagnation = self.config.stagnation;
        let restart = stagnation > 0
            && self.generation - self.best_generation >= stagnation
            && self.generation - self.last_restart >= stagnation;
        if restart {
            self.last_restart = self.generation;
        }

        let mut next: Vec<Individual> = order[..self.config.elites]
            .iter()
            .map(|&idx| self.population[idx].clone())
            .collect();
        let children: Vec<Option<Individual>> = (self.config.elites..population_size)
            .into_par_iter()
            .map_init(
                || (Scratch::default(), Vec::new()),
                |(scratch, read), index| {
                    if stop.requested() {
                        return None;
                    }
                    let mut rng = stream(self.config.seed, next_generation, index);
                    Some(if restart {
                        self.random_individual(&mut rng, repair_of(index), scratch)
                    } else {
                        self.breed(&mut rng, repair_of(index), scratch, read)
                    })
                },
            )
            .collect();
        let bred = children.iter().filter(|child| child.is_some()).count();
        self.evaluations += 2 * bred as u64;
        if bred < children.len() {
            self.stopped = true;
            return;
        }
        next.extend(children.into_iter().flatten());
        self.population = next;
        self.generation = next_generation;
        if restart && self.config.local_search && self.sim.rules() == Rules::Paper {
            // A descent of its own from the fresh population's best, which the elites'
            // offspring would otherwise crowd out before it is ever polished.
            let fresh = (self.config.elites..self.population.len())
                .min_by_key(|&idx| (self.population[idx].key(), idx));
            if let Some(idx) = fresh {
                let mut individual = self.population[idx].clone();
                self.evaluations += self.polish(&mut individual, stop);
                self.population[idx] = individual;
            }
        }
        self.after_generation(stop);
    }

    /// Updates the best individual, hill-climbing it first when asked.
    fn after_generation(&mut self, stop: Stop<'_>) {
        let best_idx = (0..self.population.len())
            .min_by_key(|&idx| (self.population[idx].key(), idx))
            .expect("population is not empty");
        if self.config.local_search && !self.population[best_idx].polished {
            let mut best = self.population[best_idx].clone();
            let spent = self.polish(&mut best, stop);
            self.evaluations += spent;
            self.population[best_idx] = best;
        }
        let fitness = self.population[best_idx].fitness;
        if fitness < self.best_fitness {
            self.best_fitness = fitness;
            self.best_generation = self.generation;
        }
    }

    fn tournament(&self, rng: &mut ChaCha8Rng) -> &Individual {
        let mut winner = &self.population[rng.random_range(0..self.population.len())];
        for _ in 1..self.config.tournament_size {
            let contender = &self.population[rng.random_range(0..self.population.len())];
            if contender.key() < winner.key() {
                winner = contender;
            }
        }
        winner
    }

    fn breed(
        &self,
        rng: &mut ChaCha8Rng,
        repair: Option<Repair>,
        scratch: &mut Scratch,
        read: &mut Vec<u32>,
    ) -> Individual {
        let parent_a = self.tournament(rng);
        let mut genes = parent_a.genes.clone();
        if rng.random_bool(self.config.crossover_rate) {
            let parent_b = self.tournament(rng);
            let n_free = self.sim.table().n_free();
            for uav in 0..self.sim.n_uavs() {
                let block = uav * n_free..(uav + 1) * n_free;
                match rng.random_range(0..3u8) {
                    0 => {}
                    1 => genes[block.clone()].copy_from_slice(&parent_b.genes[block]),
                    _ => {
                        let mut cut_a = rng.random_range(0..=n_free);
                        let mut cut_b = rng.random_range(0..=n_free);
                        if cut_a > cut_b {
                            std::mem::swap(&mut cut_a, &mut cut_b);
                        }
                        let band = block.start + cut_a..block.start + cut_b;
                        genes[band.clone()].copy_from_slice(&parent_b.genes[band]);
                    }
                }
            }
        }
        self.mutate(&mut genes, rng, scratch, read);
        let (fitness, latency) = self.evaluate(&mut genes, repair, scratch);
        Individual {
            genes,
            fitness,
            latency,
            polished: false,
        }
    }

    /// The paper's fitness and the tie-breaking latency, after repairing the genome when
    /// repair is on.
    fn evaluate(
        &self,
        genes: &mut [u8],
        repair: Option<Repair>,
        scratch: &mut Scratch,
    ) -> (u32, u32) {
        let outcome = match repair {
            Some(repair) if self.config.repair && self.sim.rules() == Rules::Paper => self
                .sim
                .simulate_repairing(genes, repair, scratch, &mut NoRecord),
            _ => self.sim.simulate(genes, scratch, &mut NoRecord),
        };
        (outcome.fitness(self.sim.max_epochs()), outcome.latency)
    }

    /// Path-directed mutation: only genes the simulation reads can change the fitness.
    fn mutate(
        &self,
        genes: &mut [u8],
        rng: &mut ChaCha8Rng,
        scratch: &mut Scratch,
        read: &mut Vec<u32>,
    ) {
        let table = self.sim.table();
        let n_free = table.n_free();
        self.read_genes(genes, scratch, read);
        read.retain(|&gene| table.n_moves(gene as usize % n_free) > 1);
        if read.is_empty() {
            return;
        }
        let mut mutated = false;
        for &gene in read.iter() {
            if rng.random_bool(self.config.mutation_rate) {
                self.flip(genes, gene as usize, rng);
                mutated = true;
            }
        }
        if !mutated {
            let gene = read[rng.random_range(0..read.len())];
            self.flip(genes, gene as usize, rng);
        }
    }

    /// Sets a gene to another of its cell's moves, uniformly.
    fn flip(&self, genes: &mut [u8], gene: usize, rng: &mut ChaCha8Rng) {
        let n_moves = self.sim.table().n_moves(gene % self.sim.table().n_free());
        let shift = rng.random_range(1..n_moves);
        genes[gene] = (genes[gene] + shift) % n_moves;
    }

    fn read_genes(&self, genes: &[u8], scratch: &mut Scratch, read: &mut Vec<u32>) {
        read.clear();
        let mut recorder = ReadGenes {
            n_free: self.sim.table().n_free(),
            genes: read,
        };
        self.sim.simulate(genes, scratch, &mut recorder);
    }

    /// Simulations one memetic step may run: a generation's worth (`population`), or on
    /// small maps up to `POLISH_WORK` genes' worth. A simulation's work grows with the
    /// field, so the step's work is bounded by the field's size times the budget, not by
    /// the cube of the field as an unbounded climb's was.
    fn polish_budget(&self) -> u64 {
        let genome = self.sim.genome_len().max(1);
        (self.config.population.max(POLISH_WORK / genome)) as u64
    }

    /// Hill-climbs an individual: first improvement over every other move of every gene on
    /// its paths, until no change lowers the fitness, the budget (`polish_budget`) is spent
    /// or a stop is requested (then the engine is marked stopped). The individual keeps every
    /// improvement found. Returns the simulations it ran.
    fn polish(&mut self, individual: &mut Individual, stop: Stop<'_>) -> u64 {
        let budget = self.polish_budget();
        let n_free = self.sim.table().n_free();
        let mut scratch = Scratch::default();
        let mut read = Vec::new();
        let mut candidate = individual.genes.clone();
        let mut evaluations = 0;
        let mut stopped = false;
        'climb: loop {
            if stop.requested() {
                stopped = true;
                break;
            }
            self.read_genes(&individual.genes, &mut scratch, &mut read);
            evaluations += 1;
            for &gene in &read {
                let gene = gene as usize;
                let original = individual.genes[gene];
                for alternative in 0..self.sim.table().n_moves(gene % n_free) {
                    if alternative == original {
                        continue;
                    }
                    for repair in [Some(Repair::Fresh), Some(Repair::Open), None] {
                        if evaluations >= budget {
                            break 'climb;
                        }
                        if stop.requested() {
                            stopped = true;
                            break 'climb;
                        }
                        candidate.copy_from_slice(&individual.genes);
                        candidate[gene] = alternative;
                        let (fitness, latency) =
                            self.evaluate(&mut candidate, repair, &mut scratch);
                        evaluations += 1;
                        if (fitness, latency) < individual.key() {
                            individual.fitness = fitness;
                            individual.latency = latency;
                            individual.genes.copy_from_slice(&candidate);
                            continue 'climb;
                        }
                        if !self.config.repair || self.sim.rules() == Rules::Revisit {
                            // Without repair the three evaluations are the same.
                            break;
                        }
                    }
                }
            }
            // No single move helps: search the walks of one UAV, then of two, anew.
            if self.respond(individual, stop, &mut scratch, &mut evaluations, budget) {
                continue 'climb;
            }
            break;
        }
        individual.polished = true;
        self.stopped |= stopped;
        evaluations
    }

    /// The memetic step's responses (see `respond`), under the paper's rules on fields of
    /// up to [`respond::RESPONSE_CELLS`] free cells, with targets whose epochs times UAVs
    /// are at most [`respond::RESPONSE_SPAN`]: for each UAV, then for each ordered
    /// pair of UAVs, a search for new walks that cover the map one epoch sooner (or at all)
    /// with every other UAV's flight unchanged. The first response whose genome simulates
    /// to a better key replaces the individual's genes. Each search spends at most
    /// [`respond::RESPONSE_NODES`] nodes and the run at most [`respond::RUN_NODES`]; the
    /// nodes count as evaluations (one per `n_free`) toward the step's `budget`. Returns
    /// whether the individual improved; a stop request, checked before each search, ends
    /// the responses and marks the engine stopped.
    fn respond(
        &mut self,
        individual: &mut Individual,
        stop: Stop<'_>,
        scratch: &mut Scratch,
        evaluations: &mut u64,
        budget: u64,
    ) -> bool {
        if self.sim.rules() != Rules::Paper
            || individual.fitness <= self.bounds.lower
            || self.sim.table().n_free() > respond::RESPONSE_CELLS
        {
            return false;
        }
        let max_epochs = self.sim.max_epochs();
        let n_uavs = self.sim.n_uavs();
        // Every epoch of a flight moves some UAV and none moves more than `n_free` times, so
        // no plan covers the map later than this: a larger target (a high `max_epochs`)
        // would only cost the searches memory and time.
        let horizon = u32::try_from(n_uavs * self.sim.table().n_free()).unwrap_or(u32::MAX);
        let target = if individual.fitness > max_epochs {
            max_epochs.min(horizon)
        } else {
            individual.fitness - 1
        };
        // A search's checks scan the other UAVs' cells over every epoch up to the target.
        if (target as usize + 1) * n_uavs > respond::RESPONSE_SPAN {
            return false;
        }
        let n_free = self.sim.table().n_free().max(1) as u64;
        let singles = (0..n_uavs).map(|uav| (uav, uav));
        let pairs =
            (0..n_uavs).flat_map(|a| (0..n_uavs).filter(move |&b| b != a).map(move |b| (a, b)));
        for (first, second) in singles.chain(pairs) {
            if stop.requested() {
                self.stopped = true;
                return false;
            }
            if *evaluations >= budget || self.response_nodes == 0 {
                return false;
            }
            let allowed = respond::RESPONSE_NODES.min(self.response_nodes);
            let nodes = std::cell::Cell::new(allowed);
            let genes = &individual.genes;
            let response = if first == second {
                respond::respond(&self.sim, genes, first, target, &nodes)
            } else {
                respond::respond_pair(&self.sim, genes, first, second, target, &nodes)
            };
            let spent = allowed - nodes.get();
            self.response_nodes -= spent;
            *evaluations += 1 + spent / n_free;
            let Some(mut genes) = response else {
                continue;
            };
            let (fitness, latency) = self.evaluate(&mut genes, None, scratch);
            *evaluations += 1;
            if (fitness, latency) < individual.key() {
                individual.fitness = fitness;
                individual.latency = latency;
                individual.genes = genes;
                return true;
            }
        }
        false
    }

    /// Runs generations until the lower bound, the generation limit or a stop request,
    /// calling `progress` after the initial population and after every generation. A stop
    /// that cut any work short (here, in `step` or in the constructor) ends the run
    /// `Cancelled`, with the best individual of the last complete generation.
    pub(crate) fn run(mut self, stop: Stop<'_>, mut progress: impl FnMut(&Progress)) -> GaRun {
        progress(&self.progress());
        let reason = loop {
            if let Some(reason) = self.reached_target() {
                break reason;
            }
            if self.stopped || stop.requested() {
                break StopReason::Cancelled;
            }
            if self.generation >= self.config.generations {
                break StopReason::Generations;
            }
            self.step(stop);
            if !self.stopped {
                progress(&self.progress());
            }
        };
        self.finish(reason)
    }

    /// The best individual so far, as a result.
    pub(crate) fn finish(self, stop: StopReason) -> GaRun {
        let best = self
            .population
            .iter()
            .enumerate()
            .min_by_key(|(idx, ind)| (ind.key(), *idx))
            .map(|(_, ind)| ind)
            .expect("population is not empty");
        GaRun {
            best_genes: best.genes.clone(),
            generations: self.generation,
            best_generation: self.best_generation,
            evaluations: self.evaluations,
            stop,
        }
    }
}
