//! A bounded property pass of what the fuzz targets (`fuzz/`) feed: random text into the
//! map parser, random JSON-ish mission bodies into the decoder and its validation. Nothing
//! may panic; what is accepted is consistent; and every combination of settings the API
//! accepts plans.

use std::sync::atomic::AtomicBool;

use gaswarm::http::error::decode_json;
use gaswarm::plan::check::check_plan;
use gaswarm::plan::{Grid, solve};
use gaswarm::wire::{CreateJobRequest, Limits};
use proptest::prelude::*;
use serde_json::{Value, json};

/// Decodes and validates a body as `POST /v1/jobs` does, without a server.
fn decode_mission(bytes: &[u8]) {
    let Ok(request) = decode_json::<CreateJobRequest>(bytes) else {
        return;
    };
    if let Ok(input) = request.to_input() {
        let _ = Limits::default().check(&input);
        // A valid request survives the store's round trip unchanged.
        let stored = serde_json::to_string(&request).unwrap();
        let back: CreateJobRequest = serde_json::from_str(&stored).unwrap();
        assert_eq!(back, request);
    }
}

/// Map text made mostly of map characters, so the parser gets past the first byte.
fn map_text() -> impl Strategy<Value = String> {
    prop::collection::vec(
        prop_oneof![
            6 => Just('.'),
            3 => Just('#'),
            2 => Just('\n'),
            1 => Just(';'),
            1 => Just(' '),
            1 => Just('\r'),
            1 => any::<char>(),
        ],
        0..200,
    )
    .prop_map(|chars| chars.into_iter().collect())
}

/// Any JSON value, a few levels deep.
fn any_json() -> impl Strategy<Value = Value> {
    let leaf = prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::from),
        any::<i64>().prop_map(Value::from),
        any::<u64>().prop_map(Value::from),
        any::<f64>().prop_map(|f| json!(f)),
        "[.#x]{0,12}".prop_map(Value::from),
    ];
    leaf.prop_recursive(3, 24, 4, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..4).prop_map(Value::from),
            prop::collection::btree_map("[a-z_]{1,10}", inner, 0..4)
                .prop_map(|map| Value::Object(map.into_iter().collect())),
        ]
    })
}

/// Missions close to valid: the right field names with random values, plus noise.
fn mission_json() -> impl Strategy<Value = Value> {
    let rows = prop::collection::vec("[.#]{1,6}", 0..6).prop_map(Value::from);
    let map = prop_oneof![
        rows.prop_map(|rows| json!({ "rows": rows })),
        "map[0-9]{1,2}".prop_map(|name| json!({ "name": name })),
        any_json(),
    ];
    let cell = (0i64..8, 0i64..8).prop_map(|(r, c)| json!([r, c]));
    let ga = (
        prop_oneof![any::<i64>().prop_map(Value::from), (0u64..60).prop_map(Value::from)],
        (0u64..4).prop_map(Value::from),
        prop_oneof![any::<f64>().prop_map(|f| json!(f)), (0.0f64..1.0).prop_map(|f| json!(f))],
    )
        .prop_map(|(population, generations, rate)| {
            json!({ "population": population, "generations": generations, "mutation_rate": rate })
        });
    (
        map,
        prop_oneof![(0u64..6).prop_map(Value::from), any_json()],
        prop::collection::vec(cell, 0..4),
        prop_oneof![Just(json!("greedy")), Just(json!("revisit")), any_json()],
        ga,
        prop::option::of(("[a-z_]{1,8}", any_json())),
    )
        .prop_map(|(map, uavs, starts, planner, ga, extra)| {
            let mut mission = json!({
                "map": map, "uavs": uavs, "starts": starts, "planner": planner, "ga": ga
            });
            if let Some((key, value)) = extra {
                mission[key] = value;
            }
            mission
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn the_map_parser_never_panics(text in map_text()) {
        if let Ok(grid) = Grid::parse(&text) {
            prop_assert!(grid.n_free() >= 1);
            prop_assert!(grid.n_free() <= grid.height() * grid.width());
        }
    }

    #[test]
    fn the_map_parser_takes_any_bytes(bytes in prop::collection::vec(any::<u8>(), 0..256)) {
        let _ = Grid::parse(&String::from_utf8_lossy(&bytes));
    }

    #[test]
    fn the_mission_decoder_takes_any_bytes(bytes in prop::collection::vec(any::<u8>(), 0..256)) {
        decode_mission(&bytes);
    }

    #[test]
    fn the_mission_decoder_takes_any_mission_shaped_json(mission in mission_json()) {
        decode_mission(mission.to_string().as_bytes());
    }
}

/// Settings anywhere in the ranges the API accepts, on small maps.
fn accepted_mission() -> impl Strategy<Value = Value> {
    let map = prop_oneof![
        (1usize..=6).prop_map(|n| json!({ "name": format!("map{n}") })),
        prop::collection::vec("[.#]{4}", 1..5).prop_map(
            |rows| json!({ "rows": rows.iter().map(|r| format!(".{r}")).collect::<Vec<_>>() })
        ),
    ];
    let ga = (
        2usize..=12,
        0u32..=3,
        (0.0f64..=1.0, 0.0f64..=1.0),
        (any::<prop::sample::Index>(), any::<prop::sample::Index>()),
        prop::option::of(1u32..=40),
        (any::<bool>(), any::<bool>(), 0u32..=4, any::<u64>()),
    )
        .prop_map(
            |(
                population,
                generations,
                (crossover, mutation),
                (tournament, elites),
                max_epochs,
                (local_search, repair, stagnation, seed),
            )| {
                let mut ga = json!({
                    "population": population,
                    "generations": generations,
                    "crossover_rate": crossover,
                    "mutation_rate": mutation,
                    "tournament_size": 1 + tournament.index(population),
                    "elites": elites.index(population),
                    "local_search": local_search,
                    "repair": repair,
                    "stagnation": stagnation,
                    "seed": seed,
                });
                if let Some(max_epochs) = max_epochs {
                    ga["max_epochs"] = json!(max_epochs);
                }
                ga
            },
        );
    let revisit = (1u32..=3, 0u64..=60, 2usize..=8, 0u32..=3).prop_map(
        |(restarts, budget, population, generations)| {
            json!({ "restarts": restarts, "budget": budget, "population": population, "generations": generations })
        },
    );
    (
        map,
        1usize..=4,
        prop_oneof![Just("paper"), Just("revisit"), Just("greedy")],
        ga,
        revisit,
        prop::collection::vec(prop_oneof![Just(1.0), Just(0.5), Just(0.25)], 0..=4),
        (any::<bool>(), 0u32..=3),
    )
        .prop_map(
            |(map, uavs, planner, ga, revisit, speeds, (return_to_start, separation))| {
                let mut mission = json!({
                    "map": map, "uavs": uavs, "planner": planner, "ga": ga, "revisit": revisit
                });
                if planner != "paper" {
                    let speeds: Vec<f64> = speeds.into_iter().take(uavs).collect();
                    mission["speeds"] = json!(speeds);
                    mission["return_to_start"] = json!(return_to_start);
                    mission["separation_epochs"] = json!(separation);
                }
                mission
            },
        )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    /// Whatever the API accepts plans: settings are valid by construction, so no accepted
    /// combination can make a planner refuse or panic, and every plan passes the checker.
    #[test]
    fn every_accepted_combination_of_settings_plans(mission in accepted_mission()) {
        let request: CreateJobRequest = decode_json(mission.to_string().as_bytes()).unwrap();
        let Ok(input) = request.to_input() else {
            // Some random maps are refused (a default start on an obstacle, cells no start
            // reaches): that is a 422, not a plan.
            return Ok(());
        };
        prop_assume!(Limits::default().check(&input).is_ok());
        let pool = gaswarm::pool(Some(1)).unwrap();
        let plan = pool.install(|| {
            solve(&input.mission, &input.settings, &AtomicBool::new(false), |_| {})
        });
        let report = check_plan(&input.mission, &plan);
        prop_assert!(report.is_ok(), "{mission}: {report:?}");
    }
}
