//! The request's validation: each fault names its field, pointer and detail; the planner
//! round-trips; the limits name their flag.

use super::*;
use crate::wire::{Limits, MIB};

/// Validates a request with the given `"geo"` on map 6; `Err` is the field and pointer.
fn check_request_geo(geo: &str) -> Result<Option<GeoRef>, (String, String)> {
    let json = format!(r#"{{"map": {{"name": "map6"}}, "uavs": 4, "geo": {geo}}}"#);
    let request: CreateJobRequest =
        serde_json::from_str(&json).map_err(|err| (err.to_string(), String::new()))?;
    request
        .to_input()
        .map(|input| input.geo)
        .map_err(|err| (err.field(), err.pointer()))
}

#[test]
fn a_request_carries_its_geo_and_a_bad_one_names_the_field() {
    let geo = check_request_geo(r#"{"origin": {"lat": 47.39, "lon": 8.54}, "cell_size_m": 10}"#)
        .unwrap()
        .unwrap();
    assert_eq!(geo.cell_size_m(), 10.0);
    let err = |geo| check_request_geo(geo).unwrap_err();
    let field = |name: &str, pointer: &str| (name.to_owned(), pointer.to_owned());
    assert_eq!(
        err(r#"{"origin": {"lat": 91, "lon": 8}, "cell_size_m": 10}"#),
        field("geo.origin.lat", "/geo/origin/lat")
    );
    assert_eq!(
        err(r#"{"origin": {"lat": 47, "lon": 181}, "cell_size_m": 10}"#),
        field("geo.origin.lon", "/geo/origin/lon")
    );
    assert_eq!(
        err(r#"{"origin": {"lat": 47, "lon": 8}, "cell_size_m": 0}"#),
        field("geo.cell_size_m", "/geo/cell_size_m")
    );
    assert_eq!(
        err(r#"{"origin": {"lat": 47, "lon": 8}, "cell_size_m": 5, "altitude_m": 9000}"#),
        field("geo.altitude_m", "/geo/altitude_m")
    );
    // Absent is no geo; null is refused like every other optional field.
    let request: CreateJobRequest =
        serde_json::from_str(r#"{"map": {"name": "map6"}, "uavs": 4}"#).unwrap();
    assert!(request.to_input().unwrap().geo.is_none());
    assert!(!serde_json::to_string(&request).unwrap().contains("geo"));
    assert!(check_request_geo("null").is_err());
}

/// Validates a request; `Err` is the field, the pointer and the detail of its error.
fn check(json: &str) -> Result<PlanInput, (String, String, String)> {
    let request: CreateJobRequest = serde_json::from_str(json).expect("the request parses");
    request
        .to_input()
        .map_err(|err| (err.field(), err.pointer(), err.detail))
}

fn fault(field: &str, pointer: &str, detail: &str) -> Result<(), (String, String, String)> {
    Err((field.to_owned(), pointer.to_owned(), detail.to_owned()))
}

#[test]
fn each_fault_names_its_field_pointer_and_detail() {
    let err = |json: &str| check(json).map(|_| ());
    assert_eq!(
        err(&format!(
            r#"{{"map": {{"rows": ["...."]}}, "uavs": 1, "label": "{}"}}"#,
            "x".repeat(MAX_LABEL_CHARS + 1)
        )),
        fault(
            "label",
            "/label",
            "label: at most 200 characters are accepted"
        )
    );
    assert_eq!(
        err(r#"{"map": {"rows": ["....", "..x."]}, "uavs": 1}"#),
        fault(
            "map.rows[1]",
            "/map/rows/1",
            "map.rows[1], column 3: unknown character 'x' (use '.' for free and '#' for obstacle)"
        )
    );
    assert_eq!(
        err(r#"{"map": {"rows": []}, "uavs": 1}"#).unwrap_err().0,
        "map.rows"
    );
    assert_eq!(
        err(r#"{"map": {"name": "map9"}, "uavs": 1}"#),
        fault(
            "map.name",
            "/map/name",
            "map.name: no built-in map \"map9\"; choose one of map1, map2, map3, map4, map5, map6"
        )
    );
    assert_eq!(
        err(r#"{"map": {"rows": ["...."], "name": "map1"}, "uavs": 1}"#),
        fault("map", "/map", "map: give either rows or name, not both")
    );
    assert_eq!(
        err(r#"{"map": {"rows": ["...."]}, "uavs": 0}"#),
        fault("uavs", "/uavs", "uavs: uavs must be at least 1")
    );
    assert_eq!(
        err(r#"{"map": {"rows": ["...."]}, "uavs": 2, "starts": [[0, 1], [0, 1]]}"#),
        fault(
            "starts[1]",
            "/starts/1",
            "starts[1]: UAV 1 and UAV 0 share the start [0, 1]"
        )
    );
    assert_eq!(
        err(r#"{"map": {"rows": ["...."]}, "uavs": 1, "ga": {"mutation_rate": 1.5}}"#),
        fault(
            "ga.mutation_rate",
            "/ga/mutation_rate",
            "ga.mutation_rate: must be a number in [0, 1], got 1.5"
        )
    );
    assert_eq!(
        err(r#"{"map": {"rows": ["...."]}, "uavs": 2, "speeds": [1, 0.3]}"#),
        fault(
            "speeds[1]",
            "/speeds/1",
            "speeds[1]: 0.3 is not a speed 1/p for a whole p from 1 to 16 (e.g. 1, 0.5, 0.25)"
        )
    );
    assert_eq!(
        err(
            r#"{"map": {"rows": ["...."]}, "uavs": 1, "planner": "paper", "return_to_start": true}"#
        )
        .unwrap_err()
        .0,
        "return_to_start"
    );
    assert_eq!(
        err(r#"{"map": {"rows": ["...."]}, "uavs": 1, "revisit": {"restarts": 0}}"#),
        fault(
            "revisit.restarts",
            "/revisit/restarts",
            "revisit.restarts: must be between 1 and 1024, got 0"
        )
    );
    assert_eq!(
        err(r#"{"map": {"rows": ["...."]}, "uavs": 1, "revisit": {"budget": 20000000}}"#),
        fault(
            "revisit.budget",
            "/revisit/budget",
            "revisit.budget: must be at most 10000000, got 20000000"
        )
    );
    assert_eq!(
        err(r#"{"map": {"rows": ["...."]}, "uavs": 1, "revisit": {"population": 1}}"#),
        fault(
            "revisit.population",
            "/revisit/population",
            "revisit.population: must be between 2 and 100000, got 1"
        )
    );
    assert_eq!(
        err(r#"{"map": {"rows": ["...."]}, "uavs": 1, "revisit": {"generations": 1000001}}"#),
        fault(
            "revisit.generations",
            "/revisit/generations",
            "revisit.generations: must be at most 1000000, got 1000001"
        )
    );
}

#[test]
fn the_limits_name_the_field_and_the_flag() {
    let input = check(
        r#"{"map": {"rows": ["....", "...."]}, "uavs": 2, "planner": "paper", "ga": {"population": 30}}"#,
    )
    .unwrap();
    let refuse = |limits: Limits| {
        limits
            .check(&input)
            .map_err(|err| (err.field(), err.pointer(), err.detail))
    };
    assert_eq!(refuse(Limits::default()), Ok(()));
    assert_eq!(
        refuse(Limits {
            max_side: 3,
            ..Limits::default()
        }),
        fault(
            "map",
            "/map",
            "map: the map is 2 x 4 cells; this server takes at most 3 x 3 (--max-map-side)"
        )
    );
    assert_eq!(
        refuse(Limits {
            max_uavs: 1,
            ..Limits::default()
        }),
        fault(
            "uavs",
            "/uavs",
            "uavs: 2 UAVs; this server takes at most 1 (--max-uavs)"
        )
    );
    assert_eq!(
        refuse(Limits {
            max_population: 20,
            ..Limits::default()
        }),
        fault(
            "ga.population",
            "/ga/population",
            "ga.population: 30; this server takes at most 20 (--max-population)"
        )
    );
    let revisit = |json: &str, limits: Limits| {
        limits
            .check(&check(json).unwrap())
            .map_err(|err| (err.field(), err.pointer(), err.detail))
    };
    let restarts = r#"{"map": {"rows": ["...."]}, "uavs": 1, "revisit": {"restarts": 300}}"#;
    assert_eq!(
        revisit(restarts, Limits::default()),
        fault(
            "revisit.restarts",
            "/revisit/restarts",
            "revisit.restarts: 300; this server takes at most 256 (--max-revisit-restarts)"
        )
    );
    let budget = r#"{"map": {"rows": ["...."]}, "uavs": 1, "planner": "greedy", "revisit": {"budget": 10000000}}"#;
    assert_eq!(
        revisit(budget, Limits::default()),
        fault(
            "revisit.budget",
            "/revisit/budget",
            "revisit.budget: 10000000; this server takes at most 100000 (--max-revisit-budget)"
        )
    );
    // The memory estimate names the UAVs, or the paper planner's population.
    let rows = vec![".".repeat(100); 100];
    let crowded = serde_json::json!({ "map": { "rows": rows }, "uavs": 200, "planner": "greedy" });
    let input = check(&crowded.to_string()).unwrap();
    let estimate = crate::wire::memory_estimate(&input);
    // 16 MiB, the grid and plan (128 bytes a cell), 32 bytes a pair and 128 a free cell.
    assert_eq!(
        estimate,
        16 * MIB + 128 * 10_000 + 32 * 2_000_000 + 128 * 10_000
    );
    // Up to 4,096 free cells, the distance rows (2 bytes a pair of free cells and 32 a free
    // cell); with sorties, the store of petal wedges; 64 bytes a pair for the timed bound.
    let small = r#"{"map": {"rows": ["........", "........"]}, "uavs": 2, "planner": "greedy"}"#;
    let rows = 2 * 16 * 16 + 32 * 16;
    let small_estimate = 16 * MIB + 128 * 16 + 32 * 32 + 128 * 16 + rows + 64 * 32;
    assert_eq!(
        crate::wire::memory_estimate(&check(small).unwrap()),
        small_estimate
    );
    let sorties = r#"{"map": {"rows": ["........", "........"]}, "uavs": 2, "planner": "greedy", "sortie_epochs": 20}"#;
    assert_eq!(
        crate::wire::memory_estimate(&check(sorties).unwrap()),
        small_estimate + 24 * MIB + 4 * 32
    );
    let limits = Limits {
        max_job_memory: 64 * MIB,
        ..Limits::default()
    };
    let refused = limits.check(&input).unwrap_err();
    assert_eq!(refused.field(), "uavs");
    assert!(
        refused.detail.contains("about 80 MiB"),
        "{}",
        refused.detail
    );
    assert!(
        refused
            .detail
            .contains("at most 64 MiB a job (--max-job-memory)")
    );
    let paper = serde_json::json!({
        "map": { "rows": vec![".".repeat(100); 100] },
        "uavs": 4,
        "planner": "paper",
        "ga": { "population": 1000 }
    });
    let refused = limits
        .check(&check(&paper.to_string()).unwrap())
        .unwrap_err();
    assert_eq!(refused.field(), "ga.population", "{}", refused.detail);
    // The decoder GA of a small map counts like a GA.
    let decoder = r#"{"map": {"rows": ["...."]}, "uavs": 1, "revisit": {"population": 50, "generations": 10}}"#;
    assert_eq!(
        revisit(
            decoder,
            Limits {
                max_evaluations: 1999,
                ..Limits::default()
            }
        ),
        fault(
            "revisit.generations",
            "/revisit/generations",
            "revisit.generations: population x generations x free cells is 2000; this server \
             takes at most 1999 (--max-evaluations)"
        )
    );
}

#[test]
fn a_planner_is_named_as_the_core_names_it_and_round_trips() {
    for planner in Planner::ALL {
        let view = PlannerView::from(planner);
        assert_eq!(Planner::from(view), planner);
        assert_eq!(
            serde_json::to_string(&view).unwrap(),
            format!("\"{}\"", planner.name())
        );
    }
    let request: CreateJobRequest =
        serde_json::from_str(r#"{"map": {"name": "map1"}, "uavs": 1}"#).unwrap();
    assert_eq!(Planner::from(request.planner), DEFAULT_PLANNER);
    // The stored form names the planner, and reads back as it was.
    let stored = serde_json::to_string(&request).unwrap();
    assert!(stored.contains(r#""planner":"revisit""#), "{stored}");
    assert_eq!(
        serde_json::from_str::<CreateJobRequest>(&stored).unwrap(),
        request
    );
}

#[test]
fn an_unknown_planner_is_refused_naming_every_choice() {
    let err = serde_json::from_str::<CreateJobRequest>(
        r#"{"map": {"name": "map1"}, "uavs": 1, "planner": "annealing"}"#,
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("annealing"), "{err}");
    for planner in Planner::ALL {
        assert!(err.contains(planner.name()), "{err}");
    }
}
