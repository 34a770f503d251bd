//! The one entry point of the core: [`Settings`] (which planner, its options and
//! parameters, checked against the mission once) and [`solve`], which dispatches to the
//! planner and cannot fail.
//!
//! It sits on top: it may use every planner, and no planner uses it. No I/O here.

use std::sync::atomic::AtomicBool;

use super::ga::GaConfig;
use super::model::{Mission, OptionsError, Plan, PlanOptions, Planner, Progress, TargetGap};
use super::paper::plan_paper;
use super::revisit::{RevisitConfig, plan_revisit};

/// Everything a planner needs besides the mission, valid by construction: each part is a
/// validated value, and [`Settings::new`] checked that the options fit the mission and the
/// planner.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    planner: Planner,
    options: PlanOptions,
    /// The paper planner's parameters; its seed seeds every planner.
    ga: GaConfig,
    revisit: RevisitConfig,
}

impl Settings {
    /// Settings for `mission`: the options must fit its UAVs (no more speeds than UAVs, one
    /// sortie limit for all or one per UAV), the planner (the paper planner flies neither
    /// home, nor sorties, nor at other speeds), and the map (every UAV can fly to each cell
    /// of its region and back within one sortie).
    ///
    /// # Errors
    /// An [`OptionsError`] naming the option at fault.
    pub fn new(
        mission: &Mission,
        planner: Planner,
        options: PlanOptions,
        ga: GaConfig,
        revisit: RevisitConfig,
    ) -> Result<Settings, OptionsError> {
        options.fit(mission.n_uavs(), planner)?;
        options.fit_sorties(mission)?;
        Ok(Settings {
            planner,
            options,
            ga,
            revisit,
        })
    }

    /// The same settings, whatever the planner stopping once the best plan is within
    /// `target_gap` of the lower bound (stop reason `TargetGap`).
    #[must_use]
    pub fn with_target_gap(mut self, target_gap: TargetGap) -> Settings {
        self.ga = self.ga.with_target_gap(target_gap);
        self.revisit = self.revisit.with_target_gap(target_gap);
        self
    }

    /// The gap to the lower bound at which the planner stops (0 unless set).
    pub fn target_gap(&self) -> TargetGap {
        self.ga.target_gap()
    }

    pub fn planner(&self) -> Planner {
        self.planner
    }

    pub fn options(&self) -> &PlanOptions {
        &self.options
    }

    pub fn ga(&self) -> &GaConfig {
        &self.ga
    }

    pub fn revisit(&self) -> &RevisitConfig {
        &self.revisit
    }

    /// The seed of every planner's random choices.
    pub fn seed(&self) -> u64 {
        self.ga.seed()
    }
}

/// Plans a mission with the planner the settings name: the one entry point of the core.
///
/// `cancel` stops the run early (the plan is then the best so far); `progress` is called
/// as the run goes.
pub fn solve(
    mission: &Mission,
    settings: &Settings,
    cancel: &AtomicBool,
    progress: impl FnMut(&Progress),
) -> Plan {
    match settings.planner {
        Planner::Paper => plan_paper(mission, &settings.ga, cancel, progress),
        planner => plan_revisit(
            mission,
            planner,
            &settings.options,
            &settings.revisit,
            settings.seed(),
            cancel,
            progress,
        ),
    }
}
