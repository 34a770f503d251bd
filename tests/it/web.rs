//! The built-in mission page: served from the binary, with its script and style sheet.

use reqwest::StatusCode;

use crate::helpers::spawn_app;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_page_and_its_assets_are_served_from_the_binary() {
    let app = spawn_app().await;
    for (path, content_type, needle) in [
        ("/", "text/html; charset=utf-8", r#"<script src="/app.js""#),
        (
            "/app.js",
            "text/javascript; charset=utf-8",
            "text/event-stream",
        ),
        ("/style.css", "text/css; charset=utf-8", "font-family"),
    ] {
        let response = app.client.get(app.url(path)).send().await.unwrap();
        assert_eq!(response.status(), StatusCode::OK, "{path}");
        let header = |name: &str| {
            response
                .headers()
                .get(name)
                .map(|value| value.to_str().unwrap().to_owned())
        };
        assert_eq!(
            header("content-type").as_deref(),
            Some(content_type),
            "{path}"
        );
        assert!(
            header("content-security-policy").is_some_and(|csp| csp.contains("default-src 'self'")),
            "{path}"
        );
        let body = response.text().await.unwrap();
        assert!(body.contains(needle), "{path} lacks {needle}");
    }
    app.stop().await;
}
