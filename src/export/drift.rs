//! How far real flight drifts from the plan, and how much drift the plan can take: per UAV,
//! the expected drift and the time margin its altitude layer and the plan's separation give,
//! with a warning where the drift can exceed the margin.
//!
//! Pure arithmetic over the built missions; no I/O.
//!
//! # The vehicle model
//!
//! A multirotor that stops at a waypoint (a hold, or a turn, which ArduCopter and PX4 fly
//! slowing to a near stop) loses `v / a` seconds against the plan, which counts every leg at
//! the full speed `v`: `v / (2a)` braking and `v / (2a)` accelerating again
//! ([`VehicleModel::ARDUCOPTER`]: `WPNAV_ACCEL` 2.5 m/s²).
//! Add the firmware's hold rounding (never early, under a second late) and the spread of the
//! starts: a second with an ArduPilot `NAV_DELAY` start, and several seconds for UAVs started
//! by hand.
//! Delays accumulate along the route, so a UAV's drift is largest at its end.
//!
//! # The margin
//!
//! UAVs on different altitude layers cannot meet in cruise, whatever their timing (the climb
//! through the lower layers at take-off is `mission`'s: see `mission::climb_hold_s`).
//! Two UAVs on one layer meet when one's lateness relative to the other bridges the time
//! between their visits of a cell: if UAV `j` enters a cell `g` epochs after UAV `i` left it,
//! a relative drift above `(g − 1)` epochs brings them within a cell of each other.
//! A plan with a separation of `k` epochs (no UAV enters a cell another occupied within the
//! last `k` epochs) has `g ≥ k + 1` everywhere, so a margin of at least `k` epochs;
//! [`report`] takes `k` and reports both the guaranteed and the plan's actual margin.

use std::collections::HashMap;

use super::mission::{FlownPlan, UavMission};
use crate::plan::Cell;

/// What a vehicle does that the plan does not model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VehicleModel {
    /// Horizontal acceleration and braking, in m/s².
    pub accel_m_s2: f64,
    /// The spread of the UAVs' starts with a common clock start, in seconds.
    pub clock_start_spread_s: f64,
    /// The spread of the UAVs' starts without one (started by hand), in seconds.
    pub hand_start_spread_s: f64,
    /// The climb rate of the take-off, in m/s.
    pub climb_m_s: f64,
}

impl VehicleModel {
    /// ArduCopter's defaults: `WPNAV_ACCEL` 2.5 m/s², `WPNAV_SPEED_UP` 2.5 m/s; `NAV_DELAY`
    /// waits for whole seconds.
    pub const ARDUCOPTER: VehicleModel = VehicleModel {
        accel_m_s2: 2.5,
        clock_start_spread_s: 1.0,
        hand_start_spread_s: 5.0,
        climb_m_s: 2.5,
    };
}

/// One UAV's drift and margin.
#[derive(Clone, Debug, PartialEq)]
pub struct UavDrift {
    pub uav: usize,
    pub altitude_m: f64,
    /// How late the UAV can be at the end of its route, in seconds.
    pub expected_drift_s: f64,
    /// The time margin before it can come within a cell of another UAV on its layer, in
    /// seconds; `None` when no other UAV on its layer flies over any of its cells.
    pub margin_s: Option<f64>,
    /// The UAV on its layer that the margin is to.
    pub closest_uav: Option<usize>,
    /// The drift of this UAV or of the closest, plus the start spread, can exceed the margin.
    pub warning: bool,
}

/// The drift report of a plan.
#[derive(Clone, Debug, PartialEq)]
pub struct DriftReport {
    /// The plan's separation `k`, in epochs.
    pub separation_epochs: u32,
    /// The margin the separation guarantees on one layer, in seconds (`k` epochs).
    pub guaranteed_margin_s: f64,
    pub epoch_s: f64,
    /// The spread of the starts assumed, in seconds.
    pub start_spread_s: f64,
    pub uavs: Vec<UavDrift>,
    /// One line per UAV whose drift can exceed its margin.
    pub warnings: Vec<String>,
}

impl From<&DriftReport> for crate::wire::DriftView {
    fn from(report: &DriftReport) -> Self {
        crate::wire::DriftView {
            separation_epochs: report.separation_epochs,
            guaranteed_margin_s: report.guaranteed_margin_s,
            epoch_s: report.epoch_s,
            start_spread_s: report.start_spread_s,
            uavs: report
                .uavs
                .iter()
                .map(|entry| crate::wire::UavDriftView {
                    uav: entry.uav,
                    altitude_m: entry.altitude_m,
                    expected_drift_s: entry.expected_drift_s,
                    margin_s: entry.margin_s,
                    closest_uav: entry.closest_uav,
                    warning: entry.warning,
                })
                .collect(),
            warnings: report.warnings.clone(),
        }
    }
}

impl DriftReport {
    /// The entry of UAV `uav`.
    pub fn uav(&self, uav: usize) -> Option<&UavDrift> {
        self.uavs.iter().find(|entry| entry.uav == uav)
    }
}

/// A UAV's stay in a cell: the mission's index, its first and its last epoch there.
type Stay = (usize, usize, usize);

/// The margin, in epochs, that a gap of `gap_epochs` between two visits of one cell leaves.
pub fn margin_epochs(gap_epochs: usize) -> usize {
    gap_epochs.saturating_sub(1)
}

/// Expected drift, margins and warnings for the built `missions` of `flown` (all of its UAVs,
/// in plan order), for a plan of separation `separation_epochs`.
pub fn report(
    flown: &FlownPlan<'_>,
    missions: &[UavMission],
    model: &VehicleModel,
    separation_epochs: u32,
    epoch_s: f64,
) -> DriftReport {
    let flight = flown.flight;
    let start_spread_s = if flight.clock_start() {
        model.clock_start_spread_s
    } else {
        model.hand_start_spread_s
    };
    let drift: Vec<f64> = missions
        .iter()
        .map(|m| m.stops as f64 * m.speed_m_s / model.accel_m_s2 + m.hold_deviation_s)
        .collect();
    // Per layer, per cell: each UAV's stays (first and last epoch).
    let mut layers: HashMap<u64, HashMap<Cell, Vec<Stay>>> = HashMap::new();
    for (idx, mission) in missions.iter().enumerate() {
        let Some(path) = flown.plan.paths.iter().find(|p| p.uav == mission.uav) else {
            continue;
        };
        let layer = layers.entry(mission.altitude_m.to_bits()).or_default();
        let mut epoch = 0;
        while epoch < path.cells.len() {
            let cell = crate::wire::cell_from_view(path.cells[epoch]);
            let first = epoch;
            while epoch + 1 < path.cells.len() && path.cells[epoch + 1] == path.cells[first] {
                epoch += 1;
            }
            layer.entry(cell).or_default().push((idx, first, epoch));
            epoch += 1;
        }
    }
    // The smallest gap of each UAV to another on its layer, and to whom.
    let mut closest: Vec<Option<(usize, usize)>> = vec![None; missions.len()];
    for stays_by_cell in layers.values_mut() {
        for stays in stays_by_cell.values_mut() {
            stays.sort_by_key(|&(_, first, _)| first);
            for pair in stays.windows(2) {
                let ((a, _, a_last), (b, b_first, _)) = (pair[0], pair[1]);
                if a == b {
                    continue;
                }
                let gap = b_first.saturating_sub(a_last);
                for (me, other) in [(a, b), (b, a)] {
                    if closest[me].is_none_or(|(best, _)| gap < best) {
                        closest[me] = Some((gap, other));
                    }
                }
            }
        }
    }
    let mut warnings = Vec::new();
    let uavs = missions
        .iter()
        .enumerate()
        .map(|(idx, mission)| {
            let margin = closest[idx].map(|(gap, other)| {
                (margin_epochs(gap) as f64 * epoch_s, other)
            });
            let warning = margin.is_some_and(|(margin_s, other)| {
                drift[idx].max(drift[other]) + start_spread_s > margin_s
            });
            if let (true, Some((margin_s, other))) = (warning, margin) {
                warnings.push(format!(
                    "UAV {} and UAV {} fly at {} m with a margin of {margin_s:.1} s, but can drift {:.1} s apart: give them their own altitude layers (flight.altitude_step_m) or a common start",
                    mission.uav,
                    missions[other].uav,
                    mission.altitude_m,
                    drift[idx].max(drift[other]) + start_spread_s
                ));
            }
            UavDrift {
                uav: mission.uav,
                altitude_m: mission.altitude_m,
                expected_drift_s: round_ms(drift[idx]),
                margin_s: margin.map(|(margin_s, _)| round_ms(margin_s)),
                closest_uav: margin.map(|(_, other)| missions[other].uav),
                warning,
            }
        })
        .collect();
    DriftReport {
        separation_epochs,
        guaranteed_margin_s: round_ms(f64::from(separation_epochs) * epoch_s),
        epoch_s,
        start_spread_s,
        uavs,
        warnings,
    }
}

/// The report of every UAV of `flown`, with [`VehicleModel::ARDUCOPTER`] and the plan's
/// separation.
///
/// # Errors
/// As [`super::mission::uav_mission`].
pub fn plan_report(flown: &FlownPlan<'_>) -> Result<DriftReport, super::ExportError> {
    let missions = flown
        .plan
        .paths
        .iter()
        .map(|path| super::mission::uav_mission(flown, path.uav))
        .collect::<Result<Vec<_>, _>>()?;
    missions_report(flown, &missions)
}

/// The report of the built `missions` of every UAV of `flown`, with
/// [`VehicleModel::ARDUCOPTER`] and the plan's separation.
///
/// # Errors
/// [`super::ExportError`] when the plan has no georeference.
pub fn missions_report(
    flown: &FlownPlan<'_>,
    missions: &[UavMission],
) -> Result<DriftReport, super::ExportError> {
    let geo = super::require_geo(flown.geo)?;
    Ok(report(
        flown,
        missions,
        &VehicleModel::ARDUCOPTER,
        flown.plan.separation_epochs,
        flown.epoch_s(geo),
    ))
}

fn round_ms(seconds: f64) -> f64 {
    (seconds * 1000.0).round() / 1000.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::mission::uav_mission;
    use crate::export::tests::{MAP, flown, geo, plan_view};
    use crate::flight::{Flight, FlightParts};
    use crate::plan::Grid;

    fn check(step: Option<f64>) -> DriftReport {
        let grid = Grid::parse(MAP).unwrap();
        // UAV 1 follows UAV 0 one epoch behind along row 0.
        let plan = plan_view(&[
            &[[0, 1], [0, 2], [0, 3], [1, 3]],
            &[[0, 0], [0, 1], [0, 2], [0, 3]],
        ]);
        let flight = Flight::new(
            FlightParts {
                altitude_step_m: step,
                ..FlightParts::default()
            },
            2,
        )
        .unwrap();
        let geo = geo(0.0);
        let flown = flown(&plan, &grid, Some(&geo), &flight);
        let missions: Vec<UavMission> = (0..2)
            .map(|uav| uav_mission(&flown, uav).unwrap())
            .collect();
        report(
            &flown,
            &missions,
            &VehicleModel::ARDUCOPTER,
            0,
            flown.epoch_s(&geo),
        )
    }

    #[test]
    fn one_layer_and_a_follower_one_epoch_behind_warns() {
        let report = check(Some(0.0));
        assert_eq!(report.uavs[0].margin_s, Some(0.0));
        assert_eq!(report.uavs[0].closest_uav, Some(1));
        // UAV 0 turns once at [0, 3]: 5 m/s / 2.5 m/s² = 2 s.
        assert_eq!(report.uavs[0].expected_drift_s, 2.0);
        assert!(report.uavs.iter().all(|u| u.warning));
        assert_eq!(report.warnings.len(), 2);
        assert_eq!(report.start_spread_s, 5.0);
    }

    #[test]
    fn own_layers_have_no_margin_to_keep() {
        let report = check(None);
        assert!(
            report
                .uavs
                .iter()
                .all(|u| u.margin_s.is_none() && !u.warning)
        );
        assert!(report.warnings.is_empty());
        assert_eq!(margin_epochs(3), 2);
    }
}
