//! Time deconfliction: turns each UAV's route (a walk over free cells, revisits allowed)
//! into trajectories in synchronized epochs that never put two UAVs in one cell and never
//! swap two UAVs along an edge.
//!
//! UAVs move in UAV order within an epoch, as in the paper's simulation, so a UAV may
//! follow another into the cell it just left, and a swap cannot happen; a UAV blocked by
//! one later in the order follows it too, once it has moved, so no UAV waits for the order
//! alone (every move is into a cell empty at that moment, so no swap or cycle arises). A
//! blocked UAV waits; when it has waited its patience (`Flight::patience`, `PATIENCE`
//! epochs unless the caller tries others) behind a UAV that is parked or
//! blocked itself, one of the two steps aside (the parked one, or else the higher-numbered
//! one, or with `Yielding::LessWork` the one with less route left) to the nearest cell off
//! the other's way, holds there until the other, however slow, can have passed, and comes
//! back if it still has a route to fly. With `Flight::round_parked`, a UAV blocked by a
//! parked one first looks for a way round it no more than two moves longer: two UAVs
//! parked side by side, where one can step aside only onto the other's way home, would
//! otherwise make way for each other without end (the caller times stalled routes again
//! with this rule).
//!
//! With a separation of `k` epochs, a UAV also waits before a cell that another UAV was in
//! within the last `k` epochs (it cannot follow closely); such a wait always ends, so it
//! never counts towards stepping aside.
//!
//! With battery limits a UAV decides its landings as it flies: before each step it checks
//! that it can still fly home from the next cell within its endurance, less a margin for
//! waits on the way; if not, it flies home, lands, waits out the swap, flies back to that
//! cell and carries on. On the ground it never steps aside during a swap (it would take
//! off), and the sorties it flew are recorded; a sortie that waits made longer than the
//! endurance leaves the timing unfinished, for the caller to retry with a larger margin.
//!
//! A timing that makes no headway ends there, unfinished, instead of at `max_epochs`:
//! when the UAVs' cells still to fly (detours and the rest of a landed route included)
//! have not reached a new low for `stall_epochs` (which, with battery limits, also allow
//! a flight home, a swap and the flight back), the UAVs keep making way for each other or
//! wait on each other for good. On a large field such a deadlock would otherwise cost an
//! epoch of searches for every epoch of the cap (four per free cell) and a trajectory as
//! long.
//!
//! It times the routes it is given and never chooses them: detours aside, every UAV flies
//! its route's cells in order. No I/O here.

use std::cmp::Reverse;
use std::collections::VecDeque;

use crate::plan::model::graph::SearchBuffers;
use crate::plan::model::{MoveTable, Stop};

/// Epochs a UAV waits before a blockage is resolved by stepping aside, unless the caller
/// asks otherwise (`Flight::patience`).
pub(super) const PATIENCE: u32 = 2;

/// The most moves a way round a parked UAV may add before the parked UAV steps aside
/// instead (its detour out and back).
const ROUND_PARKED: usize = 2;

/// How many of the next cells of a UAV's route a yielding UAV keeps clear of.
const KEEP_CLEAR: usize = 12;

const NOBODY: u32 = u32::MAX;

/// A stall is this many epochs per UAV plus twice the free cells up to `STALL_CELLS` (a
/// detour and the way back are rarely longer), times the slowest period and the
/// separation (the slowest period plus the separation epochs).
const STALL_EPOCHS: u32 = 16;

/// See `STALL_EPOCHS`.
const STALL_CELLS: usize = 1024;

/// A search for a cell to step aside to, or for a way round a blocker, gives up after
/// reaching this many cells: on a large field a blocked UAV would otherwise search the
/// whole field every epoch it waits (the same answers on fields of up to this many cells).
const DETOUR_CELLS: usize = 4096;

/// What to time.
pub(super) struct Flight<'r> {
    /// Dense start cell of each UAV.
    pub(super) starts: &'r [u32],
    /// Each UAV's route after its start: consecutive cells are neighbours (or equal).
    pub(super) routes: &'r [Vec<u32>],
    /// A UAV of period `p` moves only in epochs divisible by `p` (speed `1/p`).
    pub(super) periods: &'r [u32],
    /// Fly back to the start after the route.
    pub(super) return_to_start: bool,
    /// No UAV enters a cell that another UAV was in within the last `separation` epochs.
    pub(super) separation: u32,
    /// Battery limits, if the UAVs fly sorties.
    pub(super) sorties: Option<SortieFlight<'r>>,
    /// Who steps aside when two blocked UAVs block each other.
    pub(super) yielding: Yielding,
    /// Epochs a UAV waits behind a parked or blocked one before one of them steps aside
    /// (at least 1).
    pub(super) patience: u32,
    /// A UAV blocked by a parked one goes round it where that adds at most `ROUND_PARKED`
    /// moves, before the parked one would step aside.
    pub(super) round_parked: bool,
}

/// Battery limits for the timing, in epochs.
pub(super) struct SortieFlight<'r> {
    /// Per UAV, the most epochs one sortie may last.
    pub(super) endurance: &'r [u32],
    /// The fewest epochs on the ground between two sorties.
    pub(super) swap: u32,
    /// Per UAV, the moves from its start to every dense cell.
    pub(super) home_moves: &'r [Vec<u32>],
    /// Epochs kept in hand for waits on the way home.
    pub(super) margin: u32,
}

/// In a route flown in sorties: the UAV, back on its start, lands here and changes its
/// battery before it flies the rest (a route's petals, `sortie::petal_route`).
pub(super) const LAND: u32 = u32::MAX;

/// Timed trajectories: `cells[u][t]` is UAV `u`'s dense cell at epoch `t`.
pub(super) struct Timed {
    pub(super) cells: Vec<Vec<u32>>,
    /// The epoch at which every route cell had been visited, if that happened.
    pub(super) covered_at: Option<u32>,
    /// Whether every UAV finished its route (and, if asked or flying sorties, is back at
    /// its start), every sortie within its endurance.
    pub(super) finished: bool,
    /// With battery limits, each UAV's sorties as (take-off, landing) epochs.
    pub(super) sorties: Vec<Vec<(u32, u32)>>,
    /// Two blocked UAVs met whom the other `Yielding` rule would have sent aside the other
    /// way round: timing with that rule may give another plan.
    pub(super) contested: bool,
}

/// Which of two UAVs blocking each other steps aside.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Yielding {
    /// The higher-numbered one.
    HigherNumbered,
    /// The one with less work left (epochs of route to fly), ties to the higher-numbered:
    /// the UAV that sets the makespan keeps its way.
    LessWork,
}

/// A UAV's battery state when it flies sorties.
#[derive(Default)]
struct Battery {
    /// Off the ground, since the take-off epoch (the last one on its start).
    airborne: Option<u32>,
    /// Flying home to land.
    returning: bool,
    /// On the ground, it may take off in this epoch or later (the swap is over).
    ready_at: u32,
    /// The rest of its route, flown after the landing.
    resume: VecDeque<u32>,
    /// Moves left to fly back to where the route resumes; the margin waits until then, so
    /// that a sortie always gets there.
    transit: usize,
}

struct Uav {
    position: u32,
    queue: VecDeque<u32>,
    waited: u32,
    period: u32,
    /// After stepping aside: stay in this cell until this epoch, so that the UAV it made
    /// way for, however slow, gets past before it comes back.
    hold: Option<(u32, u32)>,
    battery: Battery,
}

/// Times the routes, stopping after `max_epochs` at the latest; `None` when a stop request
/// came first (it is checked once per epoch).
pub(super) fn deconflict(
    table: &MoveTable,
    flight: &Flight<'_>,
    max_epochs: u32,
    stop: Stop<'_>,
) -> Option<Timed> {
    let n_free = table.n_free();
    let n_uavs = flight.starts.len();
    let mut occupant = vec![NOBODY; n_free];
    // Per cell, the last UAV in it and the epoch (for the separation).
    let mut last_seen = vec![(NOBODY, 0u32); n_free];
    let separation = flight.separation;
    // Whether `uav` may enter `cell` in `epoch` as far as the separation goes: only the
    // epochs before this one are recorded, so a separation of 0 never holds a UAV back.
    let clear_of_others = |last_seen: &[(u32, u32)], cell: u32, uav: usize, epoch: u32| {
        let (last, then) = last_seen[cell as usize];
        last == NOBODY || last == uav as u32 || epoch - then > separation
    };
    let mut must_visit = vec![false; n_free];
    let mut search = SearchBuffers::default();
    let mut uavs: Vec<Uav> = (0..n_uavs)
        .map(|uav| {
            let start = flight.starts[uav];
            occupant[start as usize] = uav as u32;
            last_seen[start as usize] = (uav as u32, 0);
            let mut queue: VecDeque<u32> = flight.routes[uav].iter().copied().collect();
            for &cell in queue.iter().filter(|&&cell| cell != LAND) {
                must_visit[cell as usize] = true;
            }
            if flight.return_to_start && flight.sorties.is_none() {
                let end = queue.back().copied().unwrap_or(start);
                queue.extend(
                    search
                        .shortest_path(table, end, start, |_| true)
                        .unwrap_or_default(),
                );
            }
            Uav {
                position: start,
                queue,
                waited: 0,
                period: flight.periods[uav].max(1),
                hold: None,
                battery: Battery::default(),
            }
        })
        .collect();
    let mut sorties: Vec<Vec<(u32, u32)>> = vec![Vec::new(); n_uavs];
    let mut remaining = must_visit.iter().filter(|&&m| m).count();
    for &start in flight.starts {
        if std::mem::take(&mut must_visit[start as usize]) {
            remaining -= 1;
        }
    }
    let mut cells: Vec<Vec<u32>> = flight.starts.iter().map(|&s| vec![s]).collect();
    let mut covered_at = (remaining == 0).then_some(0);

    let mut epoch = 0;
    let mut blocked = Vec::with_capacity(n_uavs);
    let slowest = uavs.iter().map(|u| u.period).max().unwrap_or(1);
    // A flight home, the swap and the flight back reach no new low.
    let sortie_epochs = flight.sorties.as_ref().map_or(0, |limits| {
        limits.endurance.iter().copied().max().unwrap_or(0) + limits.swap
    });
    let stall_epochs = (STALL_EPOCHS * n_uavs as u32 + 2 * n_free.min(STALL_CELLS) as u32)
        .saturating_mul(slowest.saturating_add(separation))
        .saturating_add(sortie_epochs.saturating_mul(slowest));
    let mut lowest_left = usize::MAX;
    let mut low_at = 0;
    // A UAV's work left: the epochs its route and the rest of a landed one take to fly.
    let work = |state: &Uav| {
        (state.queue.len() + state.battery.resume.len()) as u64 * u64::from(state.period)
    };
    let mut contested = false;
    while epoch < max_epochs
        && uavs
            .iter()
            .any(|u| !u.queue.is_empty() || u.battery.airborne.is_some())
    {
        if stop.requested() {
            return None;
        }
        let left: usize = uavs
            .iter()
            .map(|u| u.queue.len() + u.battery.resume.len())
            .sum();
        if left < lowest_left {
            (lowest_left, low_at) = (left, epoch);
        } else if epoch - low_at > stall_epochs {
            break;
        }
        epoch += 1;
        blocked.clear();
        for uav in 0..n_uavs {
            if epoch % uavs[uav].period != 0 {
                continue;
            }
            if let Some(limits) = &flight.sorties
                && !battery_allows(
                    &mut uavs[uav],
                    uav,
                    limits,
                    flight,
                    epoch,
                    table,
                    &mut search,
                )
            {
                continue;
            }
            if let Some((cell, until)) = uavs[uav].hold {
                if epoch >= until {
                    uavs[uav].hold = None;
                } else if uavs[uav].position == cell {
                    continue;
                }
            }
            // Skip steps that stay in place.
            while uavs[uav].queue.front() == Some(&uavs[uav].position) {
                uavs[uav].queue.pop_front();
            }
            let Some(&next) = uavs[uav].queue.front() else {
                continue;
            };
            if !clear_of_others(&last_seen, next, uav, epoch) {
                continue;
            }
            let blocker = occupant[next as usize];
            if blocker == NOBODY {
                advance(&mut uavs[uav], uav, &mut occupant);
                if std::mem::take(&mut must_visit[next as usize]) {
                    remaining -= 1;
                    if remaining == 0 {
                        covered_at = Some(epoch);
                    }
                }
                continue;
            }
            blocked.push(uav);
            uavs[uav].waited += 1;
            if uavs[uav].waited < flight.patience.max(1) {
                continue;
            }
            let blocker = blocker as usize;
            // A parked blocker has flown its route and waits where it is.
            let parked = uavs[blocker].queue.is_empty();
            if !parked && uavs[blocker].waited == 0 {
                continue;
            }
            // With `round_parked`, round a parked blocker when that costs no more than its
            // stepping aside would (two moves): a parked UAV that steps aside onto the way
            // home of the UAV it let by is blocked by it in turn, and two UAVs parked side
            // by side (a corner and its neighbour) can make way for each other without end.
            if flight.round_parked
                && parked
                && reroute(
                    table,
                    &mut uavs[uav],
                    &occupant,
                    Some(ROUND_PARKED),
                    &mut search,
                )
            {
                continue;
            }
            // The parked blocker yields; between two blocked UAVs the one `flight.yielding`
            // names. A UAV changing its battery cannot take off to make way.
            let by_work =
                (work(&uavs[blocker]), Reverse(blocker)) < (work(&uavs[uav]), Reverse(uav));
            contested |= by_work != (blocker > uav) && !parked;
            let blocker_yields = match flight.yielding {
                Yielding::HigherNumbered => blocker > uav,
                Yielding::LessWork => by_work,
            };
            let (yielder, keeper) = if parked || blocker_yields {
                (blocker, uav)
            } else {
                (uav, blocker)
            };
            let swapping = |state: &Uav| {
                flight.sorties.is_some()
                    && state.battery.airborne.is_none()
                    && epoch < state.battery.ready_at
            };
            if swapping(&uavs[yielder])
                || !step_aside(
                    table,
                    &mut uavs,
                    &occupant,
                    (yielder, keeper),
                    flight,
                    epoch,
                    &mut search,
                )
            {
                // Nowhere to step aside to (the keeper's way fills the space): the blocked
                // UAV goes round the blocker instead, if there is a way.
                reroute(table, &mut uavs[uav], &occupant, None, &mut search);
            }
        }
        // A UAV blocked by one that moved later in the epoch follows it into the cell it
        // left, as a UAV later in the order would: no one waits for the order alone.
        let mut moved = true;
        while moved {
            moved = false;
            for &uav in &blocked {
                let Some(&next) = uavs[uav].queue.front() else {
                    continue;
                };
                if uavs[uav].waited == 0
                    || occupant[next as usize] != NOBODY
                    || !clear_of_others(&last_seen, next, uav, epoch)
                {
                    continue;
                }
                advance(&mut uavs[uav], uav, &mut occupant);
                moved = true;
                if std::mem::take(&mut must_visit[next as usize]) {
                    remaining -= 1;
                    if remaining == 0 {
                        covered_at = Some(epoch);
                    }
                }
            }
        }
        if let Some(limits) = &flight.sorties {
            for (uav, state) in uavs.iter_mut().enumerate() {
                let home = flight.starts[uav];
                land_or_take_off(
                    state,
                    home,
                    limits,
                    epoch,
                    &mut sorties[uav],
                    table,
                    &mut search,
                );
            }
        }
        for (uav, state) in uavs.iter().enumerate() {
            cells[uav].push(state.position);
            last_seen[state.position as usize] = (uav as u32, epoch);
        }
    }
    // Trim epochs after the last move.
    let last_move = (0..cells[0].len())
        .rev()
        .find(|&t| t == 0 || cells.iter().any(|c| c[t] != c[t - 1]))
        .unwrap_or(0);
    for trajectory in &mut cells {
        trajectory.truncate(last_move + 1);
    }
    let within = flight.sorties.as_ref().is_none_or(|limits| {
        sorties.iter().enumerate().all(|(uav, flown)| {
            flown
                .iter()
                .all(|&(first, last)| last - first <= limits.endurance[uav])
        })
    });
    let finished = within
        && uavs
            .iter()
            .all(|u| u.queue.is_empty() && u.battery.airborne.is_none());
    Some(Timed {
        cells,
        covered_at,
        finished,
        sorties,
        contested,
    })
}

/// Whether a UAV flying sorties may move in `epoch` as far as its battery goes: not while it
/// changes its battery on the ground. In the air, it turns home when its route is done or
/// when it could not get home from the route's next cell within its endurance (less the
/// margin, once it is back where its route resumes).
fn battery_allows(
    state: &mut Uav,
    uav: usize,
    limits: &SortieFlight<'_>,
    flight: &Flight<'_>,
    epoch: u32,
    table: &MoveTable,
    search: &mut SearchBuffers,
) -> bool {
    let home = flight.starts[uav];
    let Some(took_off) = state.battery.airborne else {
        // On the ground a landing of the route is behind it.
        while matches!(state.queue.front(), Some(&cell) if cell == LAND || cell == home) {
            state.queue.pop_front();
        }
        return epoch >= state.battery.ready_at;
    };
    if state.battery.returning {
        return true;
    }
    while state.queue.front() == Some(&state.position) {
        state.queue.pop_front();
    }
    if state.queue.front() == Some(&LAND) {
        if state.position == home {
            // It lands at the end of this epoch.
            return false;
        }
        // Sent away from home just before a landing (stepping aside): back first.
        let back = search
            .shortest_path(table, state.position, home, |_| true)
            .unwrap_or_default();
        for cell in back.into_iter().rev() {
            state.queue.push_front(cell);
        }
        return true;
    }
    let turn_home = match state.queue.front() {
        None => true,
        Some(&next) => {
            let margin = if state.battery.transit > 0 {
                0
            } else {
                limits.margin
            };
            let home = u64::from(limits.home_moves[uav][next as usize]) * u64::from(state.period);
            u64::from(epoch - took_off) + home + u64::from(margin)
                > u64::from(limits.endurance[uav])
        }
    };
    if turn_home {
        state.battery.resume = std::mem::take(&mut state.queue);
        state.queue = search
            .shortest_path(table, state.position, home, |_| true)
            .unwrap_or_default()
            .into();
        state.battery.returning = true;
        state.battery.transit = 0;
        state.hold = None;
    }
    true
}

/// At the end of `epoch`: a UAV on the ground that left its start took off in the epoch
/// before; one in the air back on its start with nothing more to fly out lands, records its
/// sortie, and will fly back to where its route resumes after the swap.
fn land_or_take_off(
    state: &mut Uav,
    home: u32,
    limits: &SortieFlight<'_>,
    epoch: u32,
    sorties: &mut Vec<(u32, u32)>,
    table: &MoveTable,
    search: &mut SearchBuffers,
) {
    match state.battery.airborne {
        None if state.position != home => {
            state.battery.airborne = Some(epoch - 1);
            state.battery.returning = false;
        }
        Some(took_off)
            if state.position == home
                && !state.battery.returning
                && state.queue.front() == Some(&LAND) =>
        {
            // A landing of the route: the rest of it follows the swap.
            sorties.push((took_off, epoch));
            state.queue.pop_front();
            state.battery.airborne = None;
            state.battery.ready_at = epoch + limits.swap + 1;
            state.battery.transit = 0;
        }
        Some(took_off)
            if state.position == home
                && (state.battery.returning
                    || state.queue.iter().all(|&c| c == home || c == LAND)) =>
        {
            sorties.push((took_off, epoch));
            state.battery.airborne = None;
            state.battery.returning = false;
            state.battery.ready_at = epoch + limits.swap + 1;
            let resume = std::mem::take(&mut state.battery.resume);
            state.queue.clear();
            state.battery.transit = 0;
            if let Some(&next) = resume.front() {
                // Back out by a shortest way to the cell the route resumes at.
                let mut out = search
                    .shortest_path(table, home, next, |_| true)
                    .unwrap_or_default();
                state.battery.transit = out.len();
                out.pop();
                state.queue = out.into_iter().chain(resume).collect();
            }
        }
        _ => {}
    }
}

/// Moves `uav` to the next cell of its queue, which is free.
fn advance(state: &mut Uav, uav: usize, occupant: &mut [u32]) {
    let next = state.queue.pop_front().expect("a next cell");
    occupant[state.position as usize] = NOBODY;
    occupant[next as usize] = uav as u32;
    state.position = next;
    state.waited = 0;
    state.battery.transit = state.battery.transit.saturating_sub(1);
}

/// Moves `yielder` off the next cells of `keeper`'s route: it flies to the nearest free,
/// unoccupied cell clear of them, then back to where it was if it still has a route to fly
/// or a start to return to.
fn step_aside(
    table: &MoveTable,
    uavs: &mut [Uav],
    occupant: &[u32],
    (yielder, keeper): (usize, usize),
    flight: &Flight<'_>,
    epoch: u32,
    search: &mut SearchBuffers,
) -> bool {
    let keep_clear: Vec<u32> = std::iter::once(uavs[keeper].position)
        .chain(uavs[keeper].queue.iter().copied().take(KEEP_CLEAR))
        .collect();
    let from = uavs[yielder].position;
    let Some(detour) = search.path_to_nearest_among(
        table,
        from,
        |cell| cell == from || occupant[cell as usize] == NOBODY,
        |cell| occupant[cell as usize] == NOBODY && !keep_clear.contains(&cell),
        DETOUR_CELLS,
    ) else {
        return false;
    };
    let mut queue: VecDeque<u32> = detour.iter().copied().collect();
    if !uavs[yielder].queue.is_empty() || flight.return_to_start || flight.sorties.is_some() {
        // Come back the same way, then carry on with the route (or stay home).
        queue.extend(detour.iter().rev().skip(1).copied());
        queue.push_back(from);
        queue.extend(uavs[yielder].queue.iter().copied());
        // Only a slower keeper needs the wait; a keeper as fast gets past in time.
        if uavs[keeper].period > uavs[yielder].period {
            let until =
                epoch + (detour.len() as u32 + 1) * uavs[yielder].period + 2 * uavs[keeper].period;
            uavs[yielder].hold = detour.last().map(|&cell| (cell, until));
        }
    }
    uavs[yielder].queue = queue;
    uavs[yielder].waited = 0;
    true
}

/// Replaces the start of a blocked UAV's queue, up to the first cell after its blocked
/// next one that is empty, by a shortest path through empty cells, when one exists (and,
/// with `extra`, is at most that many moves longer than the part it replaces). Whether it
/// did.
fn reroute(
    table: &MoveTable,
    state: &mut Uav,
    occupant: &[u32],
    extra: Option<usize>,
    search: &mut SearchBuffers,
) -> bool {
    // A landing in the queue (a petal's end) is as far as a way round may go.
    let Some(rejoin) = state
        .queue
        .iter()
        .skip(1)
        .take_while(|&&cell| cell != LAND)
        .position(|&cell| occupant[cell as usize] == NOBODY)
        .map(|i| i + 1)
    else {
        return false;
    };
    let target = state.queue[rejoin];
    let Some(path) = search.path_to_nearest_among(
        table,
        state.position,
        |cell| occupant[cell as usize] == NOBODY,
        |cell| cell == target,
        DETOUR_CELLS,
    ) else {
        return false;
    };
    if extra.is_some_and(|extra| path.len() > rejoin + 1 + extra) {
        return false;
    }
    let rest: Vec<u32> = state.queue.iter().skip(rejoin + 1).copied().collect();
    state.queue = path.into_iter().chain(rest).collect();
    state.waited = 0;
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::model::Grid;

    /// Two UAVs at speed 1 from `starts` along `routes`, timed with no epoch cap.
    fn time(table: &MoveTable, starts: &[u32], routes: &[Vec<u32>], yielding: Yielding) -> Timed {
        let flight = Flight {
            starts,
            routes,
            periods: &[1, 1],
            return_to_start: false,
            separation: 0,
            sorties: None,
            yielding,
            patience: PATIENCE,
            round_parked: false,
        };
        deconflict(table, &flight, u32::MAX, Stop::never()).unwrap()
    }

    #[test]
    fn a_deadlock_ends_the_timing_unfinished() {
        // Two UAVs fly at each other down a 1 x 6 corridor: neither can step aside or go
        // round. Without an end to stalls this would run to the cap (here none).
        let table = MoveTable::new(&Grid::parse("......\n").unwrap());
        let routes = vec![vec![1, 2, 3, 4, 5], vec![4, 3, 2, 1, 0]];
        let timed = time(&table, &[0, 5], &routes, Yielding::HigherNumbered);
        assert!(!timed.finished);
        // They met in the middle, which covered the corridor, and stayed there.
        assert_eq!(timed.covered_at, Some(2));
        assert_eq!(timed.cells[0].last(), Some(&2));
        assert_eq!(timed.cells[1].last(), Some(&3));
    }

    #[test]
    fn a_uav_that_goes_round_a_parked_one_ends_a_trade_of_places_without_end() {
        // Two homes side by side, the right one a corner:
        //   . . . .
        //   . . . .
        //   . # B A
        // B (UAV 0) is home from the start. A (UAV 1) flies a loop and comes home by B's
        // cell. B steps aside by the only way there is, A's home, and the two then make
        // way for each other on these cells without end. With `round_parked` A goes round
        // B instead, by the cell above its home, no longer than its way through B.
        let table = MoveTable::new(&Grid::parse("....\n....\n.#..\n").unwrap());
        let routes = vec![vec![], vec![7, 3, 2, 6, 9]];
        let flight = Flight {
            starts: &[9, 10],
            routes: &routes,
            periods: &[1, 1],
            return_to_start: true,
            separation: 0,
            sorties: None,
            yielding: Yielding::HigherNumbered,
            patience: PATIENCE,
            round_parked: false,
        };
        // Without the rule they trade places until the timing stalls.
        let stalled = deconflict(&table, &flight, u32::MAX, Stop::never()).unwrap();
        assert!(!stalled.finished);
        let flight = Flight {
            round_parked: true,
            ..flight
        };
        let timed = deconflict(&table, &flight, u32::MAX, Stop::never()).unwrap();
        assert!(timed.finished);
        assert!(timed.cells[0].iter().all(|&cell| cell == 9));
        assert_eq!(timed.cells[1].last(), Some(&10));
        // Out along its loop in four moves, a wait of its patience behind B, then home
        // round B in two.
        assert_eq!(timed.cells[1].len(), 1 + 4 + PATIENCE as usize + 2);
    }

    #[test]
    fn the_uav_with_less_work_left_steps_aside_under_that_rule() {
        // A corridor with one pocket below its middle. UAV 0 flies three cells east and is
        // nearly done when it meets UAV 1, which flies the whole corridor west: numbered
        // order sends UAV 1 aside, which costs more than sending UAV 0 into the pocket.
        let table = MoveTable::new(&Grid::parse(".......\n###.###\n").unwrap());
        let routes = vec![vec![1, 2, 3, 4], vec![5, 4, 3, 2, 1, 0]];
        let numbered = time(&table, &[0, 6], &routes, Yielding::HigherNumbered);
        let by_work = time(&table, &[0, 6], &routes, Yielding::LessWork);
        assert!(numbered.finished && by_work.finished);
        assert!(numbered.contested);
        // Under the work rule UAV 0 used the pocket (dense cell 7) and UAV 1 never left
        // the corridor's row; the plan is shorter.
        assert!(by_work.cells[0].contains(&7));
        assert!(by_work.cells[1].iter().all(|&c| c < 7));
        assert!(by_work.cells[0].len() < numbered.cells[0].len());
    }
}
