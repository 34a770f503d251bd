//! `openapi.yaml` and the router agree: every route is in the spec and every spec path is
//! routed.

use std::collections::BTreeSet;

use crate::helpers::{contract, spawn_app};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_route_is_in_the_spec_and_every_spec_path_is_routed() {
    let spec = contract();
    assert_eq!(spec["openapi"].as_str().unwrap().get(..3), Some("3.1"));
    let mut documented = BTreeSet::new();
    for (path, item) in spec["paths"].as_object().unwrap() {
        for method in ["get", "post", "put", "patch", "delete"] {
            if item.get(method).is_some() {
                documented.insert((method.to_uppercase(), path.clone()));
            }
        }
    }
    let routed: BTreeSet<(String, String)> = gaswarm::http::ROUTES
        .iter()
        .map(|(method, path)| ((*method).to_owned(), (*path).to_owned()))
        .collect();
    assert_eq!(documented, routed);

    // And the router really serves each of them (not the no-route or 405 fallbacks).
    let app = spawn_app().await;
    for (method, path) in &routed {
        let concrete = path
            .replace("{id}", "01a2722a-f5a8-72e1-a620-669d3c31beb9")
            .replace("{name}", "map1")
            .replace("{uav}", "0");
        let method = reqwest::Method::from_bytes(method.as_bytes()).unwrap();
        let response = app
            .client
            .request(method.clone(), app.url(&concrete))
            .header("content-type", "application/json")
            .body("{}")
            .send()
            .await
            .unwrap();
        let status = response.status();
        let body = response.text().await.unwrap();
        assert_ne!(status, 405, "{method} {concrete}");
        assert!(
            !body.contains("urn:gaswarm:problem:no-route"),
            "{method} {concrete}: {body}"
        );
    }
    app.stop().await;
}

/// Every JSON example in the spec (request bodies, responses) validates against its schema,
/// so the examples cannot drift from the contract either.
#[test]
fn every_example_in_the_spec_validates_against_its_schema() {
    fn check_media(media: &serde_json::Value, checked: &mut usize) {
        let Some(schema_ref) = media["schema"]["$ref"].as_str() else {
            return;
        };
        let name = schema_ref.rsplit('/').next().unwrap();
        if let Some(example) = media.get("example") {
            crate::helpers::assert_schema(name, example);
            *checked += 1;
        }
        if let Some(examples) = media.get("examples").and_then(|e| e.as_object()) {
            for example in examples.values() {
                crate::helpers::assert_schema(name, &example["value"]);
                *checked += 1;
            }
        }
    }
    fn check_content(content: &serde_json::Value, checked: &mut usize) {
        if let Some(content) = content.as_object() {
            for (media_type, media) in content {
                if media_type.contains("json") {
                    check_media(media, checked);
                }
            }
        }
    }
    let spec = contract();
    let mut checked = 0;
    for item in spec["paths"].as_object().unwrap().values() {
        for operation in item.as_object().unwrap().values() {
            check_content(&operation["requestBody"]["content"], &mut checked);
            if let Some(responses) = operation["responses"].as_object() {
                for response in responses.values() {
                    check_content(&response["content"], &mut checked);
                }
            }
        }
    }
    for response in spec["components"]["responses"]
        .as_object()
        .unwrap()
        .values()
    {
        check_content(&response["content"], &mut checked);
    }
    assert!(checked >= 8, "only {checked} examples checked");
}
