//! Connections are bounded: slow or silent clients are closed after the head and body
//! deadlines, a peer cannot hold more than its share of connections, and the others are
//! served meanwhile.

use std::net::SocketAddr;
use std::time::Duration;

use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpSocket, TcpStream};

use crate::helpers::{DEADLINE, TestApp, spawn_app_with};

/// The server's address.
fn addr(app: &TestApp) -> SocketAddr {
    app.base.trim_start_matches("http://").parse().unwrap()
}

/// A connection to the server from the loopback address `from` (all of 127.0.0.0/8 is
/// loopback on Linux, so tests can play several peers).
async fn connect_from(from: [u8; 4], to: SocketAddr) -> TcpStream {
    let socket = TcpSocket::new_v4().unwrap();
    socket.bind(SocketAddr::from((from, 0))).unwrap();
    socket.connect(to).await.expect("connect")
}

/// Everything the server sends until it closes the connection; fails the test if it is
/// still open after [`DEADLINE`].
async fn read_until_closed(stream: &mut TcpStream) -> String {
    let mut received = Vec::new();
    let mut buf = [0u8; 4096];
    let closed = tokio::time::timeout(DEADLINE, async {
        loop {
            match stream.read(&mut buf).await {
                Ok(0) | Err(_) => break,
                Ok(n) => received.extend_from_slice(&buf[..n]),
            }
        }
    })
    .await;
    assert!(closed.is_ok(), "the server kept the connection open");
    String::from_utf8_lossy(&received).into_owned()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn silent_and_half_sent_sockets_are_closed_and_others_are_served() {
    let app = spawn_app_with(|settings| {
        settings.connections.header_timeout = Duration::from_secs(3);
        settings.connections.max_connections_per_peer = 8;
    })
    .await;
    let server = addr(&app);
    // One peer opens 20 connections: half say nothing, half send half a head.
    let mut flood = Vec::new();
    for idx in 0..20 {
        let mut stream = connect_from([127, 0, 0, 2], server).await;
        if idx % 2 == 1 {
            stream
                .write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n")
                .await
                .unwrap();
        }
        flood.push(stream);
    }
    // Another client is served while they hang.
    let health = app.client.get(app.url("/healthz")).send().await.unwrap();
    assert_eq!(health.status(), 200);
    // A kept-alive connection that goes quiet after its answer is closed too.
    let mut kept_alive = connect_from([127, 0, 0, 1], server).await;
    kept_alive
        .write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")
        .await
        .unwrap();
    let answered = read_until_closed(&mut kept_alive).await;
    assert!(answered.starts_with("HTTP/1.1 200"), "{answered}");

    // The peer's connections past its cap were refused with a 503 at once; the rest were
    // closed at the head deadline, with nothing served.
    let mut refused = 0;
    for stream in &mut flood {
        let received = read_until_closed(stream).await;
        if received.starts_with("HTTP/1.1 503") {
            assert!(
                received.contains("--max-connections-per-peer"),
                "{received}"
            );
            refused += 1;
        } else {
            assert!(!received.contains("200 OK"), "{received}");
        }
    }
    assert!(refused >= 12, "{refused} of 20 refused with a cap of 8");
    // Every slot came back: the same peer is served again.
    let mut again = connect_from([127, 0, 0, 2], server).await;
    again
        .write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")
        .await
        .unwrap();
    let answered = read_until_closed(&mut again).await;
    assert!(answered.starts_with("HTTP/1.1 200"), "{answered}");
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_total_cap_refuses_with_503_and_frees_with_the_deadline() {
    let app = spawn_app_with(|settings| {
        settings.connections.header_timeout = Duration::from_secs(2);
        settings.connections.max_connections = 4;
    })
    .await;
    let server = addr(&app);
    // Five silent peers against four places (the test's own client may hold one more, kept
    // alive since the start-up check): at least one is refused at once, with a whole answer.
    let mut idle = Vec::new();
    for peer in 2..7 {
        idle.push(connect_from([127, 0, 0, peer], server).await);
    }
    let mut refused = 0;
    for stream in &mut idle {
        let received = read_until_closed(stream).await;
        if received.is_empty() {
            continue;
        }
        assert!(received.starts_with("HTTP/1.1 503"), "{received}");
        assert!(received.contains("retry-after: 1"), "{received}");
        assert!(received.contains("application/problem+json"), "{received}");
        refused += 1;
    }
    assert!(refused >= 1, "five connections against a cap of four");
    // Once the silent ones are gone, everyone is served again.
    let health = app.client.get(app.url("/healthz")).send().await.unwrap();
    assert_eq!(health.status(), 200);
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_large_head_gets_431_and_a_slow_body_a_problem() {
    let app = spawn_app_with(|settings| {
        settings.connections.body_timeout = Duration::from_secs(1);
    })
    .await;
    let huge = "x".repeat(20 * 1024);
    let response = app
        .client
        .get(app.url("/healthz"))
        .header("x-padding", huge)
        .send()
        .await
        .unwrap();
    assert_eq!(response.status(), 431);

    // Half a body, then silence: the request fails with a problem naming the flag.
    let mut stream = connect_from([127, 0, 0, 1], addr(&app)).await;
    stream
        .write_all(
            b"POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n\
              Content-Length: 100\r\n\r\n{\"map\":",
        )
        .await
        .unwrap();
    let answered = read_until_closed(&mut stream).await;
    assert!(answered.starts_with("HTTP/1.1 400"), "{answered}");
    assert!(answered.contains("application/problem+json"), "{answered}");
    assert!(answered.contains("--body-timeout"), "{answered}");
    // The server is unharmed.
    let health = app.client.get(app.url("/healthz")).send().await.unwrap();
    assert_eq!(health.status(), 200);
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_too_large_body_gets_its_413_whether_sent_first_or_asked_about() {
    let app = spawn_app_with(|settings| settings.body_limit = 1024).await;
    // A client that writes the whole body before it reads still sees the answer.
    // Megabytes, past what the sockets buffer: unread, the writes would fail.
    let body = format!("{{\"label\":\"{}\"}}", "x".repeat(3_000_000));
    let mut stream = connect_from([127, 0, 0, 1], addr(&app)).await;
    let head = format!(
        "POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n\
         Content-Length: {}\r\nConnection: close\r\n\r\n",
        body.len()
    );
    stream.write_all(head.as_bytes()).await.unwrap();
    stream.write_all(body.as_bytes()).await.unwrap();
    let answered = read_until_closed(&mut stream).await;
    assert!(answered.starts_with("HTTP/1.1 413"), "{answered}");
    assert!(answered.contains("application/problem+json"), "{answered}");
    assert!(answered.contains("--max-body-bytes"), "{answered}");

    // The same with a chunked body, whose size the head does not say.
    let mut stream = connect_from([127, 0, 0, 1], addr(&app)).await;
    stream
        .write_all(
            b"POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n\
              Transfer-Encoding: chunked\r\nConnection: close\r\n\r\n",
        )
        .await
        .unwrap();
    for chunk in body.as_bytes().chunks(8192) {
        let mut framed = format!("{:x}\r\n", chunk.len()).into_bytes();
        framed.extend_from_slice(chunk);
        framed.extend_from_slice(b"\r\n");
        stream.write_all(&framed).await.unwrap();
    }
    stream.write_all(b"0\r\n\r\n").await.unwrap();
    let answered = read_until_closed(&mut stream).await;
    assert!(answered.starts_with("HTTP/1.1 413"), "{answered}");
    assert!(answered.contains("--max-body-bytes"), "{answered}");

    // A client that asks first gets the 413 from the head, never a 100 Continue.
    let mut stream = connect_from([127, 0, 0, 1], addr(&app)).await;
    stream
        .write_all(
            b"POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n\
              Content-Length: 10000000\r\nExpect: 100-continue\r\n\r\n",
        )
        .await
        .unwrap();
    let answered = read_until_closed(&mut stream).await;
    assert!(answered.starts_with("HTTP/1.1 413"), "{answered}");
    assert!(!answered.contains("100 Continue"), "{answered}");
    let health = app.client.get(app.url("/healthz")).send().await.unwrap();
    assert_eq!(health.status(), 200);
    app.stop().await;
}
