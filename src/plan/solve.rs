//! The one entry point of the core: [`Settings`] (which planner, its options and
//! parameters) and [`solve`], which validates them and dispatches to the planner.
//!
//! It sits on top: it may use every planner, and no planner uses it. No I/O here.

use std::sync::atomic::AtomicBool;

use super::ga::{ConfigError, GaConfig};
use super::model::{Mission, OptionsError, Plan, PlanOptions, Planner, Progress};
use super::paper::plan_paper;
use super::revisit::{RevisitConfig, plan_revisit};

/// Everything a planner needs besides the mission.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    pub planner: Planner,
    pub options: PlanOptions,
    /// The paper planner's parameters; its `seed` seeds every planner.
    pub ga: GaConfig,
    pub revisit: RevisitConfig,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            planner: Planner::Paper,
            options: PlanOptions::default(),
            ga: GaConfig::default(),
            revisit: RevisitConfig::default(),
        }
    }
}

/// Why settings are invalid.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SettingsError {
    #[error(transparent)]
    Ga(#[from] ConfigError),
    #[error(transparent)]
    Options(#[from] OptionsError),
}

impl Settings {
    /// Checks the settings against a mission without planning.
    ///
    /// # Errors
    /// The first parameter or option out of range.
    pub fn validate(&self, mission: &Mission) -> Result<(), SettingsError> {
        self.options.validate(mission.n_uavs(), self.planner)?;
        self.ga.validate()?;
        Ok(())
    }
}

/// Plans a mission with the planner the settings name: the one entry point of the core.
///
/// # Errors
/// A [`SettingsError`] for invalid settings.
pub fn solve(
    mission: &Mission,
    settings: &Settings,
    cancel: &AtomicBool,
    progress: impl FnMut(&Progress),
) -> Result<Plan, SettingsError> {
    settings.validate(mission)?;
    Ok(match settings.planner {
        Planner::Paper => plan_paper(mission, &settings.ga, cancel, progress)?,
        planner => plan_revisit(
            mission,
            planner,
            &settings.options,
            &settings.revisit,
            settings.ga.seed,
            cancel,
            progress,
        )?,
    })
}
