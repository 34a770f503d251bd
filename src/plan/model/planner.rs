//! Which planner makes a plan, and the movement rules its plans obey.
//!
//! Names only: this module knows no planner's code (the dispatch is `solve`'s).

/// The planners gaswarm offers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Planner {
    /// The paper's GA: fixed movement maps, no UAV re-enters a cell it visited.
    Paper,
    /// Territories balanced by memetic local search, coverage routes that may revisit
    /// cells, and time deconfliction.
    Revisit,
    /// The constructive baseline: territories grown once from the starts, greedy routes
    /// shortened by 2-opt and Or-opt, and time deconfliction; no search over territories
    /// (further restarts only while its plan is incomplete) and no GA.
    Greedy,
}

impl Planner {
    pub const ALL: [Planner; 3] = [Planner::Paper, Planner::Revisit, Planner::Greedy];

    pub fn name(self) -> &'static str {
        match self {
            Planner::Paper => "paper",
            Planner::Revisit => "revisit",
            Planner::Greedy => "greedy",
        }
    }

    /// Parses a planner name.
    pub fn from_name(name: &str) -> Option<Planner> {
        Planner::ALL
            .into_iter()
            .find(|planner| planner.name() == name)
    }

    /// The movement rules the planner's plans obey.
    pub(crate) fn rules(self) -> Rules {
        match self {
            Planner::Paper => Rules::Paper,
            Planner::Revisit | Planner::Greedy => Rules::Revisit,
        }
    }
}

/// Movement rules a plan must obey.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Rules {
    /// No UAV re-enters a cell it visited before.
    Paper,
    /// UAVs may fly over cells they visited before.
    Revisit,
}
