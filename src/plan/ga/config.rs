//! GA parameters, their defaults and their validation.
//!
//! [`GaParameters`] are plain numbers as a caller writes them; [`GaConfig`] is a set that
//! passed validation. A `GaConfig` can only be made by [`GaConfig::new`] (or its valid
//! default), so code that receives one never checks it again.
//! Plain data: no I/O here, and nothing of how the engine uses them.

use crate::plan::model::TargetGap;

/// Parameters of a GA run, not yet validated. Defaults live in [`GaParameters::default`] and
/// are the documented CLI and API defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct GaParameters {
    /// Individuals per generation.
    pub population: usize,
    /// Generations after the initial population (the run may stop earlier).
    pub generations: u32,
    /// Probability that a child is a crossover of two parents rather than a copy of one.
    pub crossover_rate: f64,
    /// Probability that each gene on a UAV's flown path mutates (at least one always does).
    pub mutation_rate: f64,
    /// Individuals drawn per tournament; the fittest of them is a parent.
    pub tournament_size: usize,
    /// Best individuals copied unchanged into the next generation.
    pub elites: usize,
    /// Seed of every random choice of the run.
    pub seed: u64,
    /// Epoch limit of the simulation; `None` means 2 x the count bound, as in the paper (2 x
    /// the lower bound plus 8 for the revisit decoder).
    pub max_epochs: Option<u32>,
    /// Hill-climb each new best individual over the genes on its paths (a memetic step).
    pub local_search: bool,
    /// Repair genomes while evaluating them: a gene that would trap its UAV on its own trail
    /// is rewritten to a move that is still open (Lamarckian repair; the fitness is the
    /// paper's fitness of the repaired genome).
    pub repair: bool,
    /// Restart: after this many generations without a better best, every individual but
    /// the elites is drawn afresh (0: never).
    pub stagnation: u32,
}

impl Default for GaParameters {
    fn default() -> Self {
        GaParameters {
            population: 1000,
            generations: 500,
            crossover_rate: 0.9,
            mutation_rate: 0.02,
            tournament_size: 3,
            elites: 2,
            seed: 1,
            max_epochs: None,
            local_search: true,
            repair: true,
            stagnation: 50,
        }
    }
}

/// Limits on GA parameters.
pub const MAX_POPULATION: usize = 100_000;
pub const MAX_GENERATIONS: u32 = 1_000_000;
pub(crate) const MAX_EPOCHS_LIMIT: u32 = 10_000_000;

/// Why a GA configuration is invalid; `field` names the parameter.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{field}: {problem}")]
pub struct ConfigError {
    pub field: &'static str,
    pub problem: String,
}

/// A validated set of GA parameters: every value is in its range, so an engine built from it
/// cannot fail.
#[derive(Clone, Debug, PartialEq)]
pub struct GaConfig {
    parameters: GaParameters,
    /// The run stops once its best covers the map within this gap of the lower bound.
    target_gap: TargetGap,
}

impl Default for GaConfig {
    /// The documented defaults, which are valid.
    fn default() -> Self {
        GaConfig {
            parameters: GaParameters::default(),
            target_gap: TargetGap::default(),
        }
    }
}

impl GaConfig {
    /// Validates the parameters.
    ///
    /// Accepted ranges: population 2 to [`MAX_POPULATION`]; generations at most
    /// [`MAX_GENERATIONS`]; crossover and mutation rates in [0, 1]; tournament size 1 to the
    /// population; elites below the population; an epoch limit, when given, 1 to
    /// 10,000,000.
    ///
    /// # Errors
    /// A [`ConfigError`] naming the first parameter out of range.
    pub fn new(parameters: GaParameters) -> Result<GaConfig, ConfigError> {
        parameters.check()?;
        Ok(GaConfig {
            parameters,
            target_gap: TargetGap::default(),
        })
    }

    /// The parameters, all in range.
    pub fn parameters(&self) -> &GaParameters {
        &self.parameters
    }

    /// The seed of every random choice of the run.
    pub fn seed(&self) -> u64 {
        self.parameters.seed
    }

    /// The gap to the lower bound at which the run stops (0 unless set).
    pub fn target_gap(&self) -> TargetGap {
        self.target_gap
    }

    /// The same parameters, stopping once the best plan is within `target_gap` of the lower
    /// bound.
    #[must_use]
    pub fn with_target_gap(mut self, target_gap: TargetGap) -> GaConfig {
        self.target_gap = target_gap;
        self
    }

    /// The same parameters with another seed (every seed is valid).
    #[must_use]
    pub fn with_seed(mut self, seed: u64) -> GaConfig {
        self.parameters.seed = seed;
        self
    }
}

impl GaParameters {
    fn check(&self) -> Result<(), ConfigError> {
        let fail = |field, problem: String| Err(ConfigError { field, problem });
        if !(2..=MAX_POPULATION).contains(&self.population) {
            return fail(
                "population",
                format!(
                    "must be between 2 and {MAX_POPULATION}, got {}",
                    self.population
                ),
            );
        }
        if self.generations > MAX_GENERATIONS {
            return fail(
                "generations",
                format!(
                    "must be at most {MAX_GENERATIONS}, got {}",
                    self.generations
                ),
            );
        }
        for (field, rate) in [
            ("crossover_rate", self.crossover_rate),
            ("mutation_rate", self.mutation_rate),
        ] {
            if !(0.0..=1.0).contains(&rate) {
                return fail(field, format!("must be a number in [0, 1], got {rate}"));
            }
        }
        if !(1..=self.population).contains(&self.tournament_size) {
            return fail(
                "tournament_size",
                format!(
                    "must be between 1 and the population ({}), got {}",
                    self.population, self.tournament_size
                ),
            );
        }
        if self.elites >= self.population {
            return fail(
                "elites",
                format!(
                    "must be below the population ({}), got {}",
                    self.population, self.elites
                ),
            );
        }
        if let Some(max_epochs) = self.max_epochs
            && !(1..=MAX_EPOCHS_LIMIT).contains(&max_epochs)
        {
            return fail(
                "max_epochs",
                format!("must be between 1 and {MAX_EPOCHS_LIMIT}, got {max_epochs}"),
            );
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field_of(parameters: GaParameters) -> &'static str {
        GaConfig::new(parameters).unwrap_err().field
    }

    #[test]
    fn defaults_are_valid() {
        let config = GaConfig::new(GaParameters::default()).unwrap();
        assert_eq!(config, GaConfig::default());
    }

    #[test]
    fn out_of_range_parameters_are_named() {
        let base = GaParameters::default();
        assert_eq!(
            field_of(GaParameters {
                population: 1,
                ..base.clone()
            }),
            "population"
        );
        assert_eq!(
            field_of(GaParameters {
                mutation_rate: f64::NAN,
                ..base.clone()
            }),
            "mutation_rate"
        );
        assert_eq!(
            field_of(GaParameters {
                crossover_rate: -0.1,
                ..base.clone()
            }),
            "crossover_rate"
        );
        assert_eq!(
            field_of(GaParameters {
                tournament_size: 0,
                ..base.clone()
            }),
            "tournament_size"
        );
        assert_eq!(
            field_of(GaParameters {
                elites: 1000,
                ..base.clone()
            }),
            "elites"
        );
        assert_eq!(
            field_of(GaParameters {
                max_epochs: Some(0),
                ..base
            }),
            "max_epochs"
        );
    }
}
