//! Tests across the core: every plan the paper, revisit and greedy planners emit passes the
//! independent checker, on the paper maps and on random maps; runs are deterministic across
//! thread counts; and the default GA reaches the known optima with fixed seeds.

use std::sync::atomic::AtomicBool;

use proptest::prelude::*;

use super::check::check_plan;
use super::ga::sim::{NoRecord, Repair, Scratch, Simulator};
use super::model::graph::{MoveTable, UNREACHABLE, distances};
use super::*;
use crate::maps::{BUILTIN, builtin};

fn small_config(seed: u64) -> GaParameters {
    GaParameters {
        population: 40,
        generations: 15,
        seed,
        ..GaParameters::default()
    }
}

fn ga(parameters: GaParameters) -> GaConfig {
    GaConfig::new(parameters).unwrap()
}

fn revisit(parameters: RevisitParameters) -> RevisitConfig {
    RevisitConfig::new(parameters).unwrap()
}

fn settings(
    mission: &Mission,
    planner: Planner,
    (return_to_start, periods): (bool, Vec<u32>),
    ga_parameters: GaParameters,
    revisit_parameters: RevisitParameters,
) -> Settings {
    let options = PlanOptions::new(return_to_start, periods).unwrap();
    Settings::new(
        mission,
        planner,
        options,
        ga(ga_parameters),
        revisit(revisit_parameters),
    )
    .unwrap()
}

fn run(mission: &Mission, config: &GaParameters) -> Plan {
    plan_paper(
        mission,
        &ga(config.clone()),
        &AtomicBool::new(false),
        |_| {},
    )
}

/// A random connected map: obstacles drawn with `density`, then every cell outside the
/// component of the first free cell turned into an obstacle; starts drawn from its cells.
fn random_mission(
    height: usize,
    width: usize,
    mask: &[bool],
    n_uavs: usize,
    start_picks: &[usize],
) -> Option<Mission> {
    let mut free = mask.to_vec();
    let grid = Grid::from_mask(height, width, free.clone()).ok()?;
    // The first free cell is dense cell 0.
    let table = MoveTable::new(&grid);
    let dist = distances(&table, &[0]);
    for (idx, slot) in free.iter_mut().enumerate() {
        *slot = table
            .dense_of(idx)
            .is_some_and(|cell| dist[cell] != UNREACHABLE);
    }
    let grid = Grid::from_mask(height, width, free).ok()?;
    let mut cells: Vec<Cell> = grid.free_cells().collect();
    if cells.len() < n_uavs {
        return None;
    }
    let mut starts = Vec::new();
    for &pick in start_picks.iter().take(n_uavs) {
        starts.push(cells.remove(pick % cells.len()));
    }
    Mission::new(grid, n_uavs, &starts).ok()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn every_plan_on_a_random_map_passes_the_checker(
        height in 1usize..9,
        width in 1usize..9,
        mask in proptest::collection::vec(proptest::bool::weighted(0.8), 64),
        n_uavs in 1usize..5,
        picks in proptest::collection::vec(0usize..64, 4),
        seed in 0u64..1000,
        local_search in any::<bool>(),
        repair in any::<bool>(),
    ) {
        let mask = &mask[..height * width];
        if let Some(mission) = random_mission(height, width, mask, n_uavs, &picks) {
            let config = GaParameters { local_search, repair, ..small_config(seed) };
            let plan = run(&mission, &config);
            let report = check_plan(&mission, &plan);
            prop_assert!(report.is_ok(), "{:?}\n{}", report, mission.grid().to_text());
            if plan.covered {
                prop_assert!(plan.epochs >= plan.bounds.lower);
            }
        }
    }

    #[test]
    fn revisit_and_greedy_plans_on_random_maps_pass_the_checker(
        height in 1usize..12,
        width in 1usize..12,
        mask in proptest::collection::vec(proptest::bool::weighted(0.75), 144),
        n_uavs in 1usize..7,
        picks in proptest::collection::vec(0usize..144, 6),
        seed in 0u64..1000,
        greedy in any::<bool>(),
        return_to_start in any::<bool>(),
        periods in proptest::collection::vec(1u32..4, 0..6),
        separation in prop_oneof![Just(0u32), 1u32..4],
    ) {
        let mask = &mask[..height * width];
        if let Some(mission) = random_mission(height, width, mask, n_uavs, &picks) {
            let options = PlanOptions::new(
                return_to_start,
                periods.into_iter().take(mission.n_uavs()).collect(),
            )
            .unwrap()
            .with_separation(separation)
            .unwrap();
            let settings = Settings::new(
                &mission,
                if greedy { Planner::Greedy } else { Planner::Revisit },
                options,
                ga(GaParameters { seed, ..GaParameters::default() }),
                revisit(RevisitParameters { restarts: 3, budget: 200, decoder_population: 20, decoder_generations: 5, ..RevisitParameters::default() }),
            )
            .unwrap();
            let plan = solve(&mission, &settings, &AtomicBool::new(false), |_| {});
            let report = check_plan(&mission, &plan);
            prop_assert!(report.is_ok(), "{:?}\n{}", report, mission.grid().to_text());
            prop_assert!(
                plan.covered,
                "{:?} from {:?}\n{}",
                plan.note,
                mission.starts(),
                mission.grid().to_text()
            );
            prop_assert!(plan.epochs >= plan.bounds.lower);
        }
    }

    #[test]
    fn a_repaired_genome_simulates_as_the_repair_did(
        genes in proptest::collection::vec(0u8..4, 4 * 60),
        fresh in any::<bool>(),
    ) {
        let mission = Mission::new(builtin("map6").unwrap().grid().unwrap(), 4, &[]).unwrap();
        let sim = Simulator::new(&mission, 28);
        let table = sim.table();
        let mut genes: Vec<u8> = genes
            .iter()
            .enumerate()
            .map(|(idx, &g)| match table.n_moves(idx % table.n_free()) {
                0 => 0,
                n => g % n,
            })
            .collect();
        let repair = if fresh { Repair::Fresh } else { Repair::Open };
        let repaired = sim.simulate_repairing(&mut genes, repair, &mut Scratch::default(), &mut NoRecord);
        let plain = sim.simulate(&genes, &mut Scratch::default(), &mut NoRecord);
        prop_assert_eq!(repaired, plain);
    }
}

#[test]
fn plans_on_every_paper_map_pass_the_checker() {
    for map in BUILTIN {
        for n_uavs in 1..=4 {
            let mission = Mission::new(map.grid().unwrap(), n_uavs, &[]).unwrap();
            let plan = run(&mission, &small_config(3));
            check_plan(&mission, &plan).unwrap_or_else(|v| panic!("{} k={n_uavs}: {v}", map.name));
            assert_eq!(plan.covered, plan.note.is_none());
        }
    }
}

#[test]
fn the_same_seed_gives_the_same_plan_on_any_number_of_threads() {
    let mission = Mission::new(builtin("map4").unwrap().grid().unwrap(), 3, &[]).unwrap();
    let config = GaParameters {
        population: 200,
        generations: 30,
        seed: 11,
        ..GaParameters::default()
    };
    let on = |threads| {
        crate::pool(Some(threads))
            .unwrap()
            .install(|| run(&mission, &config))
    };
    let one = on(1);
    assert_eq!(one, on(2));
    assert_eq!(one, on(4));
    let other_seed = GaParameters {
        seed: 12,
        ..config.clone()
    };
    let other = crate::pool(Some(2))
        .unwrap()
        .install(|| run(&mission, &other_seed));
    // Another seed is another search: the run takes another course.
    assert_ne!(
        (&one.trajectories, one.stats.evaluations),
        (&other.trajectories, other.stats.evaluations)
    );
}

#[test]
fn the_revisit_planner_is_the_same_on_any_number_of_threads() {
    let mission = Mission::new(builtin("map5").unwrap().grid().unwrap(), 3, &[]).unwrap();
    let settings = settings(
        &mission,
        Planner::Revisit,
        (false, Vec::new()),
        GaParameters {
            seed: 5,
            ..GaParameters::default()
        },
        RevisitParameters {
            decoder_generations: 20,
            ..RevisitParameters::default()
        },
    );
    same_on_any_threads(&mission, &settings, 3);
}

#[test]
fn the_revisit_planner_is_the_same_on_any_number_of_threads_on_a_large_field() {
    // A field of more than 4096 free cells, where the territory search weighs greedy
    // routes and then, for the last part of its budget, shortened ones; and routes long
    // enough for many cut-off searches.
    let grid = generate::random_field(72, 72, 0.15, 3);
    let starts = generate::spread_starts(&grid, 4);
    let mission = Mission::new(grid, 4, &starts).unwrap();
    let n_free = mission.grid().n_free();
    assert!(n_free > 4096, "{n_free} free cells");
    let settings = settings(
        &mission,
        Planner::Revisit,
        (false, Vec::new()),
        GaParameters::default(),
        RevisitParameters {
            restarts: 6,
            budget: 100,
            ..RevisitParameters::default()
        },
    );
    assert!(same_on_any_threads(&mission, &settings, 4).covered);
}

#[test]
fn a_swarm_that_cannot_all_get_home_gets_a_truthful_plan_without_the_flight_back() {
    // Three UAVs on a ring with a tail, the first at half speed: the deconfliction cannot
    // bring them all home, so the plan covers the map and says it does not return.
    let grid = Grid::parse("...\n.#.\n...\n.##\n...\n").unwrap();
    let starts = [Cell::new(0, 0), Cell::new(0, 1), Cell::new(4, 0)];
    let mission = Mission::new(grid, 3, &starts).unwrap();
    let settings = settings(
        &mission,
        Planner::Revisit,
        (true, vec![2]),
        GaParameters::default(),
        RevisitParameters::default(),
    );
    let plan = solve(&mission, &settings, &AtomicBool::new(false), |_| {});
    check_plan(&mission, &plan).unwrap();
    assert!(plan.covered);
    if !plan.options.return_to_start() {
        assert!(plan.note.as_deref().is_some_and(|n| n.contains("get back")));
    }
}

#[test]
fn cancelling_stops_at_once_with_the_best_so_far() {
    let mission = Mission::new(builtin("map6").unwrap().grid().unwrap(), 4, &[]).unwrap();
    let plan = plan_paper(
        &mission,
        &GaConfig::default(),
        &AtomicBool::new(true),
        |_| {},
    );
    assert_eq!(plan.stats.stop, StopReason::Cancelled);
    assert_eq!(plan.stats.generations, 0);
    check_plan(&mission, &plan).unwrap();
}

/// An open `side` x `side` map with `n_uavs` UAVs at the default starts.
fn open_mission(side: usize, n_uavs: usize) -> Mission {
    let map = vec![".".repeat(side); side].join("\n");
    Mission::new(Grid::parse(&map).unwrap(), n_uavs, &[]).unwrap()
}

#[test]
fn every_planner_asked_to_stop_first_returns_a_checked_plan_at_once() {
    // Without the stop, the paper planner's first population and memetic step on this
    // field take minutes; stopped, it runs one simulation.
    let mission = open_mission(60, 4);
    for planner in [Planner::Paper, Planner::Revisit, Planner::Greedy] {
        let settings = settings(
            &mission,
            planner,
            (false, vec![]),
            GaParameters::default(),
            RevisitParameters::default(),
        );
        let plan = solve(&mission, &settings, &AtomicBool::new(true), |_| {});
        assert_eq!(plan.stats.stop, StopReason::Cancelled, "{planner:?}");
        assert!(plan.stats.evaluations <= 1, "{planner:?}: {:?}", plan.stats);
        check_plan(&mission, &plan).unwrap();
        if planner != Planner::Paper {
            assert!(!plan.covered);
            assert!(plan.note.as_deref().is_some_and(|n| n.contains("stopped")));
        }
    }
}

#[test]
fn a_stop_during_the_only_round_of_restarts_is_reported_with_its_best_plan() {
    // Walls with one gap each, which no plan crosses in the lower bound; over 500 free
    // cells, past the decoder GA's maps, so the one round of four restarts is all.
    let map: Vec<String> = (0..25)
        .map(|row| match row % 4 {
            2 => (0..25)
                .map(|col| if col == (row * 7) % 25 { '.' } else { '#' })
                .collect(),
            _ => ".".repeat(25),
        })
        .collect();
    let mission = Mission::new(Grid::parse(&map.join("\n")).unwrap(), 3, &[]).unwrap();
    let settings = settings(
        &mission,
        Planner::Revisit,
        (false, vec![]),
        GaParameters::default(),
        RevisitParameters {
            restarts: 4,
            ..RevisitParameters::default()
        },
    );
    let stop = AtomicBool::new(false);
    let plan = solve(&mission, &settings, &stop, |_| {
        stop.store(true, std::sync::atomic::Ordering::Relaxed)
    });
    assert_eq!(plan.stats.stop, StopReason::Cancelled);
    assert!(plan.covered);
    check_plan(&mission, &plan).unwrap();
}

#[test]
fn the_memetic_step_spends_at_most_its_budget() {
    // Unbounded, the hill climb of one best individual on 40 x 40 with 4 UAVs ran for
    // about a minute; each step now spends at most max(population, 2^27 / genome) = 20971
    // simulations here.
    let mission = open_mission(40, 4);
    let config = ga(GaParameters {
        population: 10,
        generations: 1,
        seed: 3,
        ..GaParameters::default()
    });
    let plan = plan_paper(&mission, &config, &AtomicBool::new(false), |_| {});
    assert_eq!(plan.stats.generations, 1);
    let budget = 20971;
    assert!(
        plan.stats.evaluations <= 10 + 2 * 8 + 2 * budget,
        "{:?}",
        plan.stats
    );
    check_plan(&mission, &plan).unwrap();
}

#[test]
fn progress_is_reported_every_generation() {
    let mission = Mission::new(builtin("map2").unwrap().grid().unwrap(), 2, &[]).unwrap();
    let mut seen = Vec::new();
    let config = ga(GaParameters {
        generations: 12,
        ..small_config(5)
    });
    let plan = plan_paper(&mission, &config, &AtomicBool::new(false), |p| {
        seen.push(*p)
    });
    let generations: Vec<u32> = seen.iter().map(|p| p.generation).collect();
    assert_eq!(
        generations,
        (0..=plan.stats.generations).collect::<Vec<_>>()
    );
    assert!(
        seen.windows(2)
            .all(|w| w[1].best_fitness <= w[0].best_fitness)
    );
    assert!(seen.windows(2).all(|w| w[1].evaluations > w[0].evaluations));
    assert_eq!(seen.last().unwrap().evaluations, plan.stats.evaluations);
}

#[test]
fn reaching_the_lower_bound_stops_early() {
    let mission = Mission::new(builtin("map1").unwrap().grid().unwrap(), 4, &[]).unwrap();
    let plan = run(
        &mission,
        &GaParameters {
            seed: 2,
            ..GaParameters::default()
        },
    );
    assert!(plan.optimal());
    assert_eq!(plan.stats.stop, StopReason::LowerBound);
    assert!(plan.stats.generations < GaParameters::default().generations);
}

/// With default settings (but 150 generations, to keep the test quick) and a fixed seed the
/// GA covers every map the paper's rules allow and lands within one epoch of the proven
/// optimum; on map 5 with 3 UAVs at the optimum itself, which only the memetic step's
/// responses reach (its single-gene changes end 2 epochs above it).
#[test]
fn default_settings_reach_the_paper_rule_optima() {
    for map in BUILTIN {
        for n_uavs in 1..=4 {
            let Some(optimum) = map.paper_optimum[n_uavs - 1] else {
                continue;
            };
            let mission = Mission::new(map.grid().unwrap(), n_uavs, &[]).unwrap();
            let config = GaParameters {
                generations: 150,
                seed: 1,
                ..GaParameters::default()
            };
            let plan = run(&mission, &config);
            assert!(plan.covered, "{} k={n_uavs} not covered", map.name);
            let slack = if (map.name, n_uavs) == ("map5", 3) {
                0
            } else {
                1
            };
            assert!(
                plan.epochs <= optimum + slack,
                "{} k={n_uavs}: {} epochs, optimum {optimum}",
                map.name,
                plan.epochs
            );
            assert!(
                plan.epochs >= optimum,
                "{} k={n_uavs} beat a proven optimum",
                map.name
            );
        }
    }
}

/// With default settings and a fixed seed the revisit planner reaches the proven revisit
/// optimum on every paper map with 1 to 4 UAVs; on map 5 with 2 UAVs only since its local
/// search kicks out of its optima and polishes the longest routes (before, 29 in 18% of
/// runs and 30 in the rest).
#[test]
fn default_settings_reach_the_revisit_optima() {
    for map in BUILTIN {
        for n_uavs in 1..=4 {
            let mission = Mission::new(map.grid().unwrap(), n_uavs, &[]).unwrap();
            let settings = settings(
                &mission,
                Planner::Revisit,
                (false, Vec::new()),
                GaParameters {
                    seed: 1,
                    ..GaParameters::default()
                },
                RevisitParameters::default(),
            );
            let plan = solve(&mission, &settings, &AtomicBool::new(false), |_| {});
            check_plan(&mission, &plan).unwrap();
            assert_eq!(
                plan.epochs,
                map.revisit_optimum[n_uavs - 1],
                "{} k={n_uavs}",
                map.name
            );
        }
    }
}

#[test]
fn a_plan_never_undercuts_a_binding_reach_bound() {
    // The room of `bounds::tests::reach_binds_when_a_lone_uav_owns_a_room`: UAV 0 alone in
    // a 4 x 4 room, three UAVs 11 to 13 cells away down a corridor.
    let mut map = String::from(".................\n");
    for _ in 0..3 {
        map.push_str("....#############\n");
    }
    let starts = [(3, 0), (0, 16), (0, 15), (0, 14)].map(|(r, c)| Cell::new(r, c));
    let mission = Mission::new(Grid::parse(&map).unwrap(), 4, &starts).unwrap();
    let plan = solve(
        &mission,
        &settings(
            &mission,
            Planner::Paper,
            (false, Vec::new()),
            GaParameters::default(),
            RevisitParameters::default(),
        ),
        &AtomicBool::new(false),
        |_| {},
    );
    assert!(plan.bounds.lower == plan.bounds.timed && plan.bounds.reach >= 12);
    assert!(
        plan.covered && plan.epochs >= plan.bounds.timed,
        "{}",
        plan.epochs
    );
}

#[test]
fn crowded_uavs_behind_a_corridor_still_get_a_complete_plan() {
    // Five UAVs of three speeds on 13 cells joined by a one-cell corridor, flying home: the
    // first restarts' routes block each other there, later ones do not.
    let grid = Grid::parse("...\n...\n.##\n...\n...\n").unwrap();
    let starts = [(1, 1), (0, 2), (1, 0), (3, 2), (3, 1)].map(|(r, c)| Cell::new(r, c));
    let mission = Mission::new(grid, 5, &starts).unwrap();
    for planner in [Planner::Revisit, Planner::Greedy] {
        let settings = settings(
            &mission,
            planner,
            (true, vec![1, 2, 3, 2]),
            GaParameters {
                seed: 0,
                ..GaParameters::default()
            },
            RevisitParameters {
                restarts: 3,
                budget: 200,
                ..RevisitParameters::default()
            },
        );
        let plan = solve(&mission, &settings, &AtomicBool::new(false), |_| {});
        assert!(
            plan.covered && plan.options.return_to_start(),
            "{:?}",
            plan.note
        );
        check_plan(&mission, &plan).unwrap();
    }
}

#[test]
fn two_regions_with_their_own_starts_are_both_covered() {
    // A wall splits the field; each region has a UAV. No single tour covers both, so the
    // split restarts grow territories instead.
    // The second has its starts crowded together like a pad, either side of a wall: crowded
    // starts get sectors from the pad only where the free cells form one region.
    let split = Grid::parse("....#....\n....#....\n....#....\n").unwrap();
    let spread = Mission::new(split, 2, &[Cell::new(0, 0), Cell::new(0, 8)]).unwrap();
    let walled = Grid::parse("..........\n##########\n..........\n..........\n").unwrap();
    let crowded = Mission::new(walled, 2, &[Cell::new(0, 4), Cell::new(2, 5)]).unwrap();
    for (mission, planner) in [spread, crowded]
        .iter()
        .flat_map(|m| [(m, Planner::Revisit), (m, Planner::Greedy)])
    {
        let settings = settings(
            mission,
            planner,
            (false, Vec::new()),
            GaParameters::default(),
            RevisitParameters::default(),
        );
        let plan = solve(mission, &settings, &AtomicBool::new(false), |_| {});
        check_plan(mission, &plan).unwrap();
        assert!(plan.covered, "{:?}", plan.note);
    }
}

#[test]
fn a_target_gap_allows_the_epochs_whose_gap_is_within_it() {
    // (lower bound, gap in percent, the most epochs within the gap).
    let cases = [
        (20, 0.0, 20),
        (20, 4.9, 20),
        (20, 5.0, 21),
        (20, 10.0, 22),
        (30, 10.0, 33),
        (7, 100.0, 14),
        (0, 50.0, 0),
        (u32::MAX, 1000.0, u32::MAX),
    ];
    for (lower, pct, expected) in cases {
        let gap = TargetGap::new(pct).unwrap();
        assert_eq!(gap.target_epochs(lower), expected, "{lower} {pct}");
    }
    for pct in [-0.1, 1000.1, f64::NAN, f64::INFINITY] {
        assert_eq!(
            TargetGap::new(pct).map_err(|err| err.to_string()),
            Err(format!(
                "the target gap must be a percentage from 0 to 1000, got {pct}"
            ))
        );
    }
}

/// Every planner stops once its plan is within the target gap: the plan is valid, within the
/// gap, and took no more work than the search without a target; on these fields the search
/// stops at the target, short of both the bound and its own limit.
#[test]
fn every_planner_stops_within_its_target_gap() {
    let grid = generate::random_field(16, 16, 0.2, 3);
    let starts = generate::spread_starts(&grid, 4);
    let field = Mission::new(grid, 4, &starts).unwrap();
    // Under the paper's rules UAVs trap themselves on fields with walls: an open yard.
    let yard = Mission::new(Grid::parse(&"........\n".repeat(8)).unwrap(), 2, &[]).unwrap();
    for planner in [Planner::Paper, Planner::Revisit, Planner::Greedy] {
        let mission = if planner == Planner::Paper {
            &yard
        } else {
            &field
        };
        let ga_parameters = GaParameters {
            population: 60,
            generations: 300,
            seed: 5,
            ..GaParameters::default()
        };
        let base = settings(
            mission,
            planner,
            (false, Vec::new()),
            ga_parameters,
            RevisitParameters::default(),
        );
        let unbounded = solve(mission, &base, &AtomicBool::new(false), |_| {});
        let gap = TargetGap::new(60.0).unwrap();
        let targeted = solve(
            mission,
            &base.clone().with_target_gap(gap),
            &AtomicBool::new(false),
            |_| {},
        );
        check_plan(mission, &targeted).unwrap_or_else(|v| panic!("{planner:?}: {v}"));
        assert!(targeted.covered, "{planner:?}");
        if planner == Planner::Greedy {
            // One restart and no search: the same plan, which stops at the target when it
            // is within it.
            assert_eq!(targeted.epochs, unbounded.epochs);
            let within = unbounded.epochs <= gap.target_epochs(unbounded.bounds.lower);
            assert_eq!(
                targeted.stats.stop == StopReason::TargetGap,
                within && unbounded.epochs > unbounded.bounds.lower
            );
        } else {
            assert_eq!(targeted.stats.stop, StopReason::TargetGap, "{planner:?}");
            assert!(
                targeted.epochs <= gap.target_epochs(targeted.bounds.lower),
                "{planner:?}: {} epochs, bound {}",
                targeted.epochs,
                targeted.bounds.lower
            );
            assert!(
                targeted.stats.evaluations < unbounded.stats.evaluations,
                "{planner:?}: the target saved no work"
            );
        }
    }
}

/// Solves `mission` on 1 to `max_threads` worker threads: the plan passes the checker and
/// is the same on every count. The plan on one thread.
fn same_on_any_threads(mission: &Mission, settings: &Settings, max_threads: usize) -> Plan {
    let on = |threads| {
        crate::pool(Some(threads))
            .unwrap()
            .install(|| solve(mission, settings, &AtomicBool::new(false), |_| {}))
    };
    let one = on(1);
    check_plan(mission, &one).unwrap();
    for threads in 2..=max_threads {
        assert_eq!(one, on(threads), "{threads} threads");
    }
    one
}

/// Battery-limited sorties on a mission: the endurance `fraction` of the way between the
/// shortest sortie every UAV can fly (to its farthest cell and back) and twice that.
fn sortie_settings(
    mission: &Mission,
    planner: Planner,
    (extra, swap, home): (u32, u32, bool),
) -> Settings {
    let grid = mission.grid();
    let table = MoveTable::new(grid);
    let farthest = mission
        .starts()
        .iter()
        .map(|&start| {
            let start = table.dense_of(grid.index(start)).unwrap() as u32;
            distances(&table, &[start])
                .into_iter()
                .filter(|&d| d != UNREACHABLE)
                .max()
                .unwrap_or(0)
        })
        .max()
        .unwrap_or(1);
    let endurance = (2 * farthest).max(2) + extra;
    let options = PlanOptions::new(home, Vec::new())
        .unwrap()
        .with_sorties(vec![endurance], swap)
        .unwrap();
    Settings::new(
        mission,
        planner,
        options,
        GaConfig::default(),
        revisit(RevisitParameters {
            restarts: 4,
            budget: 200,
            ..RevisitParameters::default()
        }),
    )
    .unwrap()
}

#[test]
fn sortie_plans_on_random_fields_pass_the_checker() {
    for seed in 0..6u64 {
        let grid = generate::random_field(14, 18, 0.15, seed);
        let pad = seed % 2 == 1;
        let n_uavs = 2 + seed as usize % 3;
        let starts = if pad {
            generate::pad_starts(&grid, n_uavs, generate::top_middle(&grid))
        } else {
            generate::spread_starts(&grid, n_uavs)
        };
        let mission = Mission::new(grid, n_uavs, &starts).unwrap();
        for planner in [Planner::Revisit, Planner::Greedy] {
            // With return to start as well, the closed tours compete with the sorties.
            for (extra, swap, home) in [(0, 0, false), (6, 3, false), (30, 10, false), (6, 3, true)]
            {
                let settings = sortie_settings(&mission, planner, (extra, swap, home));
                let plan = solve(&mission, &settings, &AtomicBool::new(false), |_| {});
                check_plan(&mission, &plan).unwrap_or_else(|v| {
                    panic!("seed {seed}, {planner:?}, +{extra}/{swap}, home {home}: {v}")
                });
                assert!(
                    plan.covered,
                    "seed {seed}, pad {pad}, {planner:?}, +{extra}/{swap}, home {home}: {:?}",
                    plan.note
                );
                assert!(plan.epochs >= plan.bounds.sortie && plan.bounds.sortie > 0);
                let limits = plan.options.sorties().unwrap();
                for t in &plan.trajectories {
                    assert!(
                        t.sorties
                            .iter()
                            .all(|s| s.epochs() <= limits.endurance(t.uav))
                    );
                }
            }
        }
    }
}

#[test]
fn a_short_battery_needs_several_sorties_and_the_plan_says_so() {
    let grid = generate::random_field(16, 16, 0.1, 2);
    let starts = generate::spread_starts(&grid, 2);
    let mission = Mission::new(grid, 2, &starts).unwrap();
    let settings = sortie_settings(&mission, Planner::Revisit, (4, 5, false));
    let plan = solve(&mission, &settings, &AtomicBool::new(false), |_| {});
    check_plan(&mission, &plan).unwrap();
    assert!(plan.covered);
    assert!(plan.trajectories.iter().all(|t| t.sorties.len() >= 2));
    // Every UAV ends its last sortie on its start, and the plan ends with the last landing.
    let last = plan
        .trajectories
        .iter()
        .filter_map(|t| t.sorties.last())
        .map(|s| s.last)
        .max();
    assert_eq!(last, Some(plan.epochs));
}

#[test]
fn a_plus_is_flown_two_arms_a_sortie_as_the_bound_says() {
    // Four arms of 5 cells round the UAV, sorties of 20 epochs (the farthest cell and
    // back, twice): two arms a sortie, out and back each, and the swap between. The
    // sortie bound sees that no sortie takes a third arm.
    let mission = Mission::new(generate::plus(5), 1, &[Cell::new(5, 5)]).unwrap();
    let settings = sortie_settings(&mission, Planner::Revisit, (10, 3, false));
    let plan = solve(&mission, &settings, &AtomicBool::new(false), |_| {});
    check_plan(&mission, &plan).unwrap();
    assert_eq!(plan.bounds.sortie, 2 * 20 + 3);
    assert_eq!(plan.epochs, plan.bounds.sortie);
    assert_eq!(plan.trajectories[0].sorties.len(), 2);
}

#[test]
fn sortie_plans_are_the_same_on_any_number_of_threads() {
    let grid = generate::random_field(20, 20, 0.1, 4);
    let starts = generate::pad_starts(&grid, 3, generate::top_middle(&grid));
    let mission = Mission::new(grid, 3, &starts).unwrap();
    let settings = sortie_settings(&mission, Planner::Revisit, (10, 4, false));
    same_on_any_threads(&mission, &settings, 4);
}

#[test]
fn the_paper_planner_refuses_sorties_and_an_unreachable_cell_is_named() {
    let mission = open_mission(6, 1);
    let options = PlanOptions::default().with_sorties(vec![40], 0).unwrap();
    let err = Settings::new(
        &mission,
        Planner::Paper,
        options.clone(),
        GaConfig::default(),
        RevisitConfig::default(),
    )
    .unwrap_err();
    assert!(matches!(err, OptionsError::Unsupported { .. }), "{err}");
    // The farthest cell is `far` moves away: `2 far` epochs there and back.
    let home = mission.starts()[0];
    let far = mission
        .grid()
        .free_cells()
        .map(|c| c.manhattan(home))
        .max()
        .unwrap() as u32;
    let first_far = mission
        .grid()
        .free_cells()
        .find(|c| c.manhattan(home) as u32 == far)
        .unwrap();
    let fits = |endurance: u32| {
        Settings::new(
            &mission,
            Planner::Revisit,
            PlanOptions::default()
                .with_sorties(vec![endurance], 0)
                .unwrap(),
            GaConfig::default(),
            RevisitConfig::default(),
        )
    };
    assert_eq!(
        fits(2 * far - 1).unwrap_err(),
        OptionsError::SortieReach {
            uav: 0,
            cell: first_far,
            endurance: 2 * far - 1,
            needed: u64::from(2 * far)
        }
    );
    assert!(fits(2 * far).is_ok());
    let two = PlanOptions::default()
        .with_sorties(vec![30, 30], 0)
        .unwrap();
    assert!(matches!(
        Settings::new(
            &mission,
            Planner::Greedy,
            two,
            GaConfig::default(),
            RevisitConfig::default()
        ),
        Err(OptionsError::SortieCount {
            given: 2,
            n_uavs: 1
        })
    ));
}

#[test]
fn the_sortie_bound_is_exact_on_a_corridor_flown_from_its_middle() {
    // Home in the middle of a corridor of 2a + 1 cells, an endurance of 2a: each side takes
    // its own sortie of 2a epochs, with the swap between them, and no plan does better.
    for (a, swap) in [(2usize, 3u32), (3, 0), (4, 7)] {
        let grid = Grid::parse(&".".repeat(2 * a + 1)).unwrap();
        let mission = Mission::new(grid, 1, &[Cell::new(0, a)]).unwrap();
        let options = PlanOptions::default()
            .with_sorties(vec![2 * a as u32], swap)
            .unwrap();
        let bounds = Bounds::with_options(&mission, &options);
        let optimum = 4 * a as u32 + swap;
        assert_eq!(bounds.sortie, optimum, "a {a}, swap {swap}");
        let settings = Settings::new(
            &mission,
            Planner::Revisit,
            options,
            GaConfig::default(),
            RevisitConfig::default(),
        )
        .unwrap();
        let plan = solve(&mission, &settings, &AtomicBool::new(false), |_| {});
        check_plan(&mission, &plan).unwrap();
        assert_eq!(plan.epochs, optimum);
        assert!(plan.optimal());
    }
    // From its end, one sortie out and back covers it: the bound allows exactly that.
    let grid = Grid::parse("....").unwrap();
    let mission = Mission::new(grid, 1, &[Cell::new(0, 0)]).unwrap();
    let options = PlanOptions::default().with_sorties(vec![6], 9).unwrap();
    assert_eq!(Bounds::with_options(&mission, &options).sortie, 6);
}

#[test]
fn a_cell_one_uav_cannot_reach_in_a_sortie_goes_to_one_that_can() {
    // UAV 0 at the left end of a corridor of 21 cells, UAV 1 at the right end: with sorties
    // of 24 epochs neither reaches the far end and back (40 epochs), but every cell has a
    // UAV within 12 moves.
    let grid = Grid::parse(&".".repeat(21)).unwrap();
    let mission = Mission::new(grid, 2, &[Cell::new(0, 0), Cell::new(0, 20)]).unwrap();
    for (endurance, swap) in [(24u32, 0u32), (24, 3), (30, 1)] {
        let options = PlanOptions::default()
            .with_sorties(vec![endurance], swap)
            .unwrap();
        for planner in [Planner::Revisit, Planner::Greedy] {
            let settings = Settings::new(
                &mission,
                planner,
                options.clone(),
                GaConfig::default(),
                RevisitConfig::default(),
            )
            .unwrap();
            let plan = solve(&mission, &settings, &AtomicBool::new(false), |_| {});
            check_plan(&mission, &plan).unwrap();
            assert!(
                plan.covered,
                "{endurance}/{swap} {planner:?}: {:?}",
                plan.note
            );
            assert!(plan.epochs >= plan.bounds.sortie);
        }
    }
    // 16 epochs reach 8 moves out: the middle cells, 9 and 10 moves from either end, are
    // out of every UAV's reach, and the settings name the first.
    let options = PlanOptions::default().with_sorties(vec![16], 0).unwrap();
    let err = Settings::new(
        &mission,
        Planner::Revisit,
        options,
        GaConfig::default(),
        RevisitConfig::default(),
    )
    .unwrap_err();
    assert_eq!(
        err,
        OptionsError::SortieReach {
            uav: 0,
            cell: Cell::new(0, 9),
            endurance: 16,
            needed: 18
        }
    );
}

/// A revisit plan with return to start of `grid` from `starts`, checked.
fn closed_plan(grid: Grid, starts: &[Cell], restarts: u32, budget: u64) -> Plan {
    let mission = Mission::new(grid, starts.len(), starts).unwrap();
    let settings = settings(
        &mission,
        Planner::Revisit,
        (true, Vec::new()),
        GaParameters::default(),
        RevisitParameters {
            restarts,
            budget,
            ..RevisitParameters::default()
        },
    );
    let plan = solve(&mission, &settings, &AtomicBool::new(false), |_| {});
    check_plan(&mission, &plan).unwrap_or_else(|v| panic!("{v}\n{}", mission.grid().to_text()));
    assert!(
        plan.covered && plan.options.return_to_start(),
        "{:?}",
        plan.note
    );
    plan
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn closed_tours_on_random_fields_and_mazes_pass_the_checker(
        side in 6usize..20,
        kind in 0u8..3,
        n_uavs in 1usize..9,
        pad in any::<bool>(),
        seed in 0u64..1000,
    ) {
        let grid = match kind {
            0 => generate::random_field(side, side, 0.0, seed),
            1 => generate::random_field(side, side, 0.25, seed),
            _ => generate::maze_field(side, side, 2, 0.1, seed),
        };
        let n_uavs = n_uavs.min(grid.n_free());
        let starts = if pad {
            generate::pad_starts(&grid, n_uavs, generate::top_middle(&grid))
        } else {
            generate::spread_starts(&grid, n_uavs)
        };
        let plan = closed_plan(grid, &starts, 4, 300);
        prop_assert!(plan.epochs >= plan.bounds.lower);
    }
}

#[test]
fn closed_tours_on_an_open_field_meet_the_count_bound() {
    // 16 x 16 cells of whole 2 x 2 blocks, 4 UAVs on the border: tours of 64 cells each.
    let grid = generate::random_field(16, 16, 0.0, 0);
    let starts = generate::spread_starts(&grid, 4);
    let plan = closed_plan(grid, &starts, 4, 1000);
    assert_eq!(plan.bounds.count, 64);
    assert_eq!(plan.epochs, 64);
}

#[test]
fn closed_tours_balanced_as_they_are_flown_meet_the_bound_on_open_fields() {
    // Before the closed tours were balanced with their flights home, both plans ended 2
    // epochs above the bound (52 and 100).
    for (side, n_uavs, bound) in [(24, 12, 50), (28, 8, 98)] {
        let grid = generate::random_field(side, side, 0.0, 0);
        let starts = generate::spread_starts(&grid, n_uavs);
        let plan = closed_plan(grid, &starts, 4, 1000);
        assert_eq!(plan.bounds.lower, bound, "{side} x {side}, {n_uavs} UAVs");
        assert_eq!(plan.epochs, bound, "{side} x {side}, {n_uavs} UAVs");
    }
}

#[test]
fn closed_tours_are_the_same_on_any_number_of_threads() {
    let grid = generate::maze_field(24, 24, 2, 0.1, 7);
    let starts = generate::spread_starts(&grid, 6);
    let mission = Mission::new(grid, 6, &starts).unwrap();
    let settings = settings(
        &mission,
        Planner::Revisit,
        (true, Vec::new()),
        GaParameters::default(),
        RevisitParameters {
            restarts: 8,
            budget: 500,
            ..RevisitParameters::default()
        },
    );
    same_on_any_threads(&mission, &settings, 3);
}
