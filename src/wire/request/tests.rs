use super::*;

/// Validates a request with the given `"geo"` on map 6; `Err` is the field and pointer.
fn check_request_geo(geo: &str) -> Result<Option<GeoRef>, (String, String)> {
    let json = format!(r#"{{"map": {{"name": "map6"}}, "uavs": 4, "geo": {geo}}}"#);
    let request: CreateJobRequest =
        serde_json::from_str(&json).map_err(|err| (err.to_string(), String::new()))?;
    request
        .to_input()
        .map(|input| input.geo)
        .map_err(|err| (err.field, err.pointer))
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
