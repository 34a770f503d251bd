//! The closed tours: closed covering walks of their territories, as long as their cells
//! where the territory is made of whole blocks.

use super::*;
use crate::plan::model::{Grid, Mission, PlanOptions};

fn table(map: &str) -> MoveTable {
    MoveTable::new(
        Mission::new(Grid::parse(map).unwrap(), 1, &[])
            .unwrap()
            .grid(),
    )
}

/// Checks that `route` from `start` is a walk of moves that covers every cell labelled
/// `uav` and can fly back; returns its length in moves with the flight back.
fn closed_walk(table: &MoveTable, labels: &[u32], uav: u32, start: u32, route: &[u32]) -> usize {
    let mut seen = vec![false; table.n_free()];
    seen[start as usize] = true;
    let mut here = start;
    for &cell in route {
        assert!(table.adjacent(here, cell), "{here} -> {cell} is no move");
        seen[cell as usize] = true;
        here = cell;
    }
    for cell in 0..table.n_free() {
        assert!(
            seen[cell] || labels[cell] != uav,
            "cell {cell} of UAV {uav} is left out"
        );
    }
    let back = SearchBuffers::default()
        .within(table, here, start, u32::MAX)
        .unwrap();
    route.len() + back as usize
}

/// The tour of the cells labelled `uav` from the dense cell at `start`: its length with the
/// flight back, checked to be a closed covering walk.
fn check(map: &str, labels: Option<&[u32]>, uav: u32, start: (usize, usize)) -> usize {
    let table = table(map);
    let all = vec![0; table.n_free()];
    let labels = labels.unwrap_or(&all);
    let start = (0..table.n_free() as u32)
        .find(|&c| {
            let at = table.cell(c as usize);
            (at.row, at.col) == start
        })
        .unwrap();
    let blocks = Blocks::new(&table, &[start]);
    let mut search = SearchBuffers::default();
    let route = closed_tour(
        &table,
        &blocks,
        labels,
        uav,
        start,
        &mut search,
        Stop::never(),
    )
    .unwrap();
    closed_walk(&table, labels, uav, start, &route)
}

#[test]
fn whole_blocks_make_a_hamiltonian_cycle() {
    let open = "........\n........\n........\n........\n........\n........\n";
    for start in [(0, 0), (2, 3), (5, 7), (3, 0)] {
        assert_eq!(check(open, None, 0, start), 48, "from {start:?}");
    }
    // Blocks round a hole and along corridors two cells wide: one cycle through them all.
    let ring = "......\n......\n..##..\n..##..\n......\n......\n..##..\n..##..\n";
    assert_eq!(check(ring, None, 0, (0, 0)), 40);
}

#[test]
fn cells_in_no_block_are_inserted_at_little_cost() {
    // An odd side: a strip of single cells along the tour costs nothing per pair of cells.
    let seven = ".......\n.......\n.......\n.......\n";
    let length = check(seven, None, 0, (0, 0));
    assert!((28..=30).contains(&length), "{length}");
    // Obstacles in odd places and a dead end one cell wide: still a closed covering walk.
    let ragged = ".......#..\n..#.......\n.....#....\n##........\n.......###\n...#......\n";
    let cells = ragged.chars().filter(|&c| c == '.').count();
    let length = check(ragged, None, 0, (0, 0));
    assert!(
        length >= cells && length <= cells + cells / 4,
        "{length} for {cells}"
    );
}

#[test]
fn a_territory_in_pieces_and_a_start_outside_it_are_flown() {
    // Dense cells of a 4 x 6 open map: UAV 1 owns the left two columns and the right two,
    // and starts in the middle, which is UAV 0's.
    let map = "......\n......\n......\n......\n";
    let labels: Vec<u32> = (0..24).map(|c| u32::from(c % 6 < 2 || c % 6 > 3)).collect();
    let length = check(map, Some(&labels), 1, (0, 2));
    assert!((16..=22).contains(&length), "{length}");
    let length = check(map, Some(&labels), 0, (3, 3));
    assert_eq!(length, 8);
}

#[test]
fn a_block_with_two_starts_is_split() {
    let table = table("....\n....\n");
    let blocks = Blocks::new(&table, &[0, 1]);
    assert_eq!(blocks.cells.len(), 1, "only the right block stays whole");
    let nodes = Nodes::new(&table, &blocks);
    assert_eq!(nodes.len(), 5);
    assert_ne!(nodes.node_of[0], nodes.node_of[1]);
}

#[test]
fn a_uav_walled_in_by_its_neighbour_is_offered_far_nodes() {
    // A T: a bar two cells high on a stem two cells wide, two UAVs side by side at the
    // stem's foot. UAV 1 has nothing but its start; UAV 0 flies the rest.
    let map = "..........\n..........\n####..####\n####..####\n####..####\n####..####\n";
    let table = table(map);
    let dense = |row: i64, col: i64| table.dense_at(row, col).unwrap() as u32;
    let starts = [dense(5, 4), dense(5, 5)];
    let options = PlanOptions::new(true, Vec::new()).unwrap();
    let plan = crate::plan::revisit::restart::tests::planning(table, &starts, &options);
    let blocks = Blocks::new(&plan.table, &starts);
    let nodes = Nodes::new(&plan.table, &blocks);
    let seeds: Vec<u32> = starts.iter().map(|&s| nodes.node_of[s as usize]).collect();
    let mut labels = vec![0; nodes.len()];
    labels[seeds[1] as usize] = 1;
    let cells = nodes.cell_labels(&labels);
    let mut search = SearchBuffers::default();
    let (routes, costs): (Vec<_>, Vec<_>) = (0..2)
        .map(|uav| plan.tour(&blocks, &cells, uav, &mut search).unwrap())
        .unzip();
    let mut tours = TourSearch {
        plan: &plan,
        blocks: &blocks,
        nodes: &nodes,
        seeds: &seeds,
        cells,
        labels,
        routes,
        costs,
        evaluations: 0,
        budget: 1000,
        work: 0,
        work_budget: 1_000_000,
        offers: true,
        failed: FailedMoves::new(2),
        search,
    };
    assert_eq!(tours.costs, [28, 0]);
    // Its only boundary move leaves UAV 0's tour as long: it flies over that cell anyway.
    let moves = boundary_moves(&nodes, &tours.labels, 0, seeds[0]);
    assert_eq!(moves.len(), 1);
    for (node, to) in moves {
        assert_eq!(tours.try_move(node, 0, to as usize), Some(false));
    }
    assert_eq!(tours.cells, nodes.cell_labels(&tours.labels));
    // A far node of the bar, flown to over UAV 0's stem.
    let mut near = Vec::new();
    assert_eq!(tours.remote_move(&[0, 1], &mut near), Some(true));
    assert_eq!(tours.cells, nodes.cell_labels(&tours.labels));
    assert!(
        tours.costs[0] < 28 && tours.costs[1] < 28,
        "{:?}",
        tours.costs
    );
    // From there the boundary moves share the bar out.
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let routes = tours.improve(&mut rng).unwrap();
    let mut seen = vec![false; plan.table.n_free()];
    let none = vec![NONE; plan.table.n_free()];
    let mut longest = 0;
    for (uav, route) in routes.iter().enumerate() {
        longest = longest.max(closed_walk(&plan.table, &none, 0, starts[uav], route));
        for &cell in route.iter().chain(&starts[uav..=uav]) {
            seen[cell as usize] = true;
        }
    }
    assert!(seen.iter().all(|&s| s), "every cell is flown");
    assert!(longest <= 20, "{longest} moves");
}
