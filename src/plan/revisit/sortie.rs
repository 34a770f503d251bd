//! Battery-limited sorties, as the territory search weighs them: a route cut into sorties
//! the way deconfliction flies it without conflicts (follow the route while the UAV can
//! still get home within its endurance, then fly home, change the battery, fly back to
//! where it stopped), and the epochs that takes.
//!
//! Deconfliction decides the real landings as it times the routes; this estimate only ranks
//! territories, so that those far from home get fewer cells. No I/O here.

/// A UAV's battery limits and the way home, for [`sortie_cost`].
pub(super) struct Battery<'a> {
    /// Its start, dense.
    pub(super) home: u32,
    /// Moves from its start to every dense cell.
    pub(super) home_moves: &'a [u32],
    /// The most epochs one sortie may last.
    pub(super) endurance: u32,
    /// The fewest epochs on the ground between two sorties.
    pub(super) swap: u32,
    /// It moves every `period` epochs.
    pub(super) period: u32,
}

/// The epochs, without conflicts, to fly `route` (the cells after the start) in sorties,
/// the last one ending on the start: every move takes `period` epochs, a sortie turns home
/// before a cell it could not get home from in time, and every landing but the last is
/// followed by the swap.
pub(super) fn sortie_cost(route: &[u32], battery: &Battery<'_>) -> u64 {
    let period = u64::from(battery.period.max(1));
    let endurance = u64::from(battery.endurance);
    let home_time = |cell: u32| u64::from(battery.home_moves[cell as usize]) * period;
    let mut epochs = 0u64;
    // Epochs since take-off; 0 on the ground (before the first move).
    let mut elapsed = 0u64;
    let mut position = battery.home;
    for &next in route {
        if next == position {
            continue;
        }
        if elapsed > 0 && elapsed + period + home_time(next) > endurance {
            // Home, the swap, and straight back out to `next`.
            epochs += home_time(position) + u64::from(battery.swap) + home_time(next);
            elapsed = home_time(next);
        } else {
            epochs += period;
            elapsed += period;
        }
        position = next;
    }
    epochs + home_time(position)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cost of `route` from cell 0, with `moves` the moves home from each cell.
    fn cost(route: &[u32], moves: &[u32], endurance: u32, swap: u32) -> u64 {
        sortie_cost(
            route,
            &Battery {
                home: 0,
                home_moves: moves,
                endurance,
                swap,
                period: 1,
            },
        )
    }

    #[test]
    fn one_sortie_is_the_route_and_the_way_home() {
        assert_eq!(cost(&[1, 2, 3], &[0, 1, 2, 3], 6, 5), 6);
        assert_eq!(cost(&[1, 2, 3, 2, 1], &[0, 1, 2, 3], 6, 5), 6);
    }

    #[test]
    fn a_short_battery_lands_changes_and_flies_back_out() {
        // Home in the middle of a corridor: one side (4 epochs), the swap, the other side.
        let moves = [0, 1, 2, 1, 2];
        assert_eq!(cost(&[1, 2, 1, 0, 3, 4], &moves, 4, 5), 4 + 5 + 4);
        // Cut on the way back in: at 1 it cannot reach 2 and get home in time, so it lands,
        // swaps, and flies straight out to 2.
        let moves = [0, 1, 2, 3];
        assert_eq!(cost(&[1, 2, 3, 2, 1, 2, 3], &moves, 6, 1), 6 + 1 + 6);
    }
}
