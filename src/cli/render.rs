//! Text drawings of a plan, for people reading a terminal.

use gaswarm::plan::{Grid, Plan};

/// The symbol of UAV `uav`: 0-9, then a-z, then A-Z, then `*`.
pub(crate) fn uav_symbol(uav: usize) -> char {
    const SYMBOLS: &[u8] = b"0123456789abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ";
    SYMBOLS.get(uav).map_or('*', |&b| b as char)
}

/// Draws the map with each cell marked by the first UAV that visits it: `#` obstacle,
/// `.` never visited, a UAV symbol otherwise; starts are listed below.
pub(crate) fn render(grid: &Grid, plan: &Plan) -> String {
    let mut owner: Vec<Option<(usize, usize)>> = vec![None; grid.height() * grid.width()];
    for trajectory in &plan.trajectories {
        for (epoch, &cell) in trajectory.cells.iter().enumerate() {
            let slot = &mut owner[grid.index(cell)];
            if slot.is_none_or(|(first_epoch, _)| epoch < first_epoch) {
                *slot = Some((epoch, trajectory.uav));
            }
        }
    }
    let mut text = String::new();
    for row in 0..grid.height() {
        for col in 0..grid.width() {
            let cell = gaswarm::plan::Cell::new(row, col);
            text.push(if !grid.is_free(cell) {
                '#'
            } else {
                owner[grid.index(cell)].map_or('.', |(_, uav)| uav_symbol(uav))
            });
        }
        text.push('\n');
    }
    for trajectory in &plan.trajectories {
        text.push_str(&format!(
            "UAV {} ({}): start {}, {} cells\n",
            trajectory.uav,
            uav_symbol(trajectory.uav),
            trajectory.cells[0],
            trajectory.cells.len()
        ));
    }
    text.push_str(&format!(
        "epochs {} (lower bound {}), covered {}\n",
        plan.epochs, plan.bounds.lower, plan.covered
    ));
    text
}
