//! The lint of `deploy/compose.yaml` (no Docker engine runs here): PostgreSQL and two replicas
//! behind a proxy, each with a health check, started in order, the replicas on the database
//! by a URL `gaswarm serve` accepts, and the proxy's upstreams naming both replicas.

use std::str::FromStr;

use serde_json::Value;

fn compose() -> Value {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/deploy/compose.yaml"))
        .expect("deploy/compose.yaml");
    serde_norway::from_str(&text).expect("deploy/compose.yaml is YAML")
}

#[test]
fn the_compose_file_runs_two_replicas_on_one_database_behind_a_proxy() {
    let compose = compose();
    let services = compose["services"].as_object().expect("services");
    let mut names: Vec<&str> = services.keys().map(String::as_str).collect();
    names.sort_unstable();
    assert_eq!(names, ["gaswarm-a", "gaswarm-b", "postgres", "proxy"]);
    for (name, service) in services {
        let test = service["healthcheck"]["test"]
            .as_array()
            .unwrap_or_else(|| panic!("{name} has a health check"));
        assert_eq!(test[0], "CMD", "{name}: an exec-form health check");
        assert!(service["image"].is_string(), "{name} names its image");
    }
    let postgres = &services["postgres"];
    let user = postgres["environment"]["POSTGRES_USER"].as_str().unwrap();
    let db = postgres["environment"]["POSTGRES_DB"].as_str().unwrap();
    for name in ["gaswarm-a", "gaswarm-b"] {
        let replica = &services[name];
        assert_eq!(
            replica["build"]["context"], "..",
            "{name} builds the repository"
        );
        let url = replica["environment"]["GASWARM_DATABASE_URL"]
            .as_str()
            .unwrap_or_else(|| panic!("{name} has GASWARM_DATABASE_URL"));
        gaswarm::jobs::DatabaseUrl::from_str(url)
            .unwrap_or_else(|err| panic!("{name}: {url}: {err}"));
        assert!(
            url.starts_with(&format!("postgres://{user}:"))
                && url.ends_with(&format!("@postgres:5432/{db}")),
            "{name} reaches the postgres service as its user and database: {url}"
        );
        assert_eq!(
            replica["depends_on"]["postgres"]["condition"], "service_healthy",
            "{name} waits for the database"
        );
        let lease = replica["environment"]["GASWARM_LEASE"].as_str().unwrap();
        humantime::parse_duration(lease).expect("a lease gaswarm serve reads");
    }
    let proxy = &services["proxy"];
    for name in ["gaswarm-a", "gaswarm-b"] {
        assert_eq!(proxy["depends_on"][name]["condition"], "service_healthy");
    }
    let mounted = proxy["volumes"][0].as_str().unwrap();
    let (file, _) = mounted
        .strip_prefix("./")
        .and_then(|m| m.split_once(':'))
        .expect("the proxy mounts its configuration");
    let config = std::fs::read_to_string(format!("{}/deploy/{file}", env!("CARGO_MANIFEST_DIR")))
        .expect("the proxy's configuration");
    let upstream: Vec<&str> = config
        .lines()
        .filter_map(|line| line.trim().strip_prefix("server "))
        // An upstream's server line, not the `server {` block.
        .filter(|rest| rest.ends_with(';'))
        .filter_map(|rest| rest.split_whitespace().next())
        .collect();
    assert_eq!(upstream, ["gaswarm-a:8080", "gaswarm-b:8080"]);
    assert!(
        config.contains("proxy_buffering off"),
        "event streams unbuffered"
    );
    assert_eq!(proxy["ports"][0], "8080:8080");
}
