//! The gaswarm binary: parses arguments and calls the library.

use std::sync::atomic::AtomicBool;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Parser;

mod cli;

use cli::{Cli, Command, ExportCommandArgs, HealthcheckArgs, PlanArgs, ServeArgs};
use gaswarm::plan::{Grid, Mission, solve};
use gaswarm::wire::PlanView;

fn main() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Plan(args) => plan(args),
        Command::Export(args) => export(args),
        Command::Experiment(args) => cli::experiment::run(&args),
        Command::Bench(args) => cli::bench::run(&args),
        Command::Scale(args) => cli::scale::run(&args),
        Command::Serve(args) => serve(&args),
        Command::Healthcheck(args) => healthcheck(&args),
    }
}

fn serve(args: &ServeArgs) -> Result<()> {
    gaswarm::telemetry::init(args.log_format);
    let settings = args.settings().map_err(anyhow::Error::msg)?;
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .thread_name("gaswarm-io")
        .build()
        .context("cannot start the async runtime")?;
    runtime.block_on(async {
        let listener = tokio::net::TcpListener::bind(&args.addr)
            .await
            .with_context(|| format!("cannot listen on {}", args.addr))?;
        let addr = listener.local_addr()?;
        // Tests and scripts that bind port 0 read the address from this line.
        println!("gaswarm listening on http://{addr}");
        std::io::Write::flush(&mut std::io::stdout())?;
        gaswarm::server::serve(listener, settings, shutdown_signal())
            .await
            .context("the server failed")
    })
}

/// Completes on SIGINT (Ctrl-C) or SIGTERM (what container runtimes send).
async fn shutdown_signal() {
    let interrupt = async {
        if tokio::signal::ctrl_c().await.is_err() {
            std::future::pending::<()>().await;
        }
    };
    #[cfg(unix)]
    let terminate = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut signal) => {
                signal.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let terminate = std::future::pending::<()>();
    tokio::select! {
        () = interrupt => {}
        () = terminate => {}
    }
}

/// GETs /healthz with a plain HTTP/1.1 request, so the container image needs no curl.
fn healthcheck(args: &HealthcheckArgs) -> Result<()> {
    use std::io::{Read, Write};
    use std::net::{SocketAddr, TcpStream, ToSocketAddrs};
    use std::time::Duration;

    let mut addr: SocketAddr = args
        .addr
        .to_socket_addrs()
        .with_context(|| format!("invalid address {}", args.addr))?
        .next()
        .with_context(|| format!("{} resolves to nothing", args.addr))?;
    if addr.ip().is_unspecified() {
        addr.set_ip(match addr {
            SocketAddr::V4(_) => std::net::Ipv4Addr::LOCALHOST.into(),
            SocketAddr::V6(_) => std::net::Ipv6Addr::LOCALHOST.into(),
        });
    }
    let timeout = Duration::from_secs(args.timeout_secs.max(1));
    let mut stream = TcpStream::connect_timeout(&addr, timeout)
        .with_context(|| format!("cannot connect to {addr}"))?;
    stream.set_read_timeout(Some(timeout))?;
    stream.set_write_timeout(Some(timeout))?;
    write!(
        stream,
        "GET /healthz HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n"
    )?;
    let mut head = [0u8; 64];
    let read = stream.read(&mut head)?;
    let status_line = String::from_utf8_lossy(&head[..read]);
    if status_line.starts_with("HTTP/1.1 200") || status_line.starts_with("HTTP/1.0 200") {
        println!("healthy: {addr}");
        Ok(())
    } else {
        bail!(
            "unhealthy: {addr} answered {:?}",
            status_line.lines().next().unwrap_or("")
        )
    }
}

fn plan(args: PlanArgs) -> Result<()> {
    let text = std::fs::read_to_string(&args.map)
        .with_context(|| format!("cannot read map file {}", args.map.display()))?;
    let grid = Grid::parse(&text).with_context(|| format!("invalid map {}", args.map.display()))?;
    let mission = Mission::new(grid, args.uavs, &args.starts).context("invalid mission")?;
    // Checked before planning, so a typo does not cost a GA run.
    let geo = args.export.geo().context("invalid georeference")?;
    let settings = args.settings();
    settings.validate(&mission).context("invalid settings")?;
    let pool = gaswarm::pool(args.threads)?;
    let started = Instant::now();
    let cancel = AtomicBool::new(false);
    let plan = pool
        .install(|| solve(&mission, &settings, &cancel, |_| {}))
        .context("invalid settings")?;
    let view = PlanView::new(&plan, started.elapsed().as_millis() as u64);
    if args.render {
        eprint!("{}", cli::render::render(mission.grid(), &plan));
    }
    println!("{}", serde_json::to_string_pretty(&view)?);
    if let Some(dir) = &args.export.dir {
        if geo.is_none() {
            eprintln!(
                "no georeference (--geo, or --geo-lat, --geo-lon and --cell-size): only the SVG"
            );
        }
        for path in gaswarm::export::write::write_all(dir, &view, mission.grid(), geo.as_ref())? {
            eprintln!("wrote {}", path.display());
        }
    }
    Ok(())
}

fn export(args: ExportCommandArgs) -> Result<()> {
    let dir = args
        .export
        .dir
        .as_ref()
        .context("--export DIR is required")?;
    let geo = args.export.geo().context("invalid georeference")?;
    let text = std::fs::read_to_string(&args.map)
        .with_context(|| format!("cannot read map file {}", args.map.display()))?;
    let grid = Grid::parse(&text).with_context(|| format!("invalid map {}", args.map.display()))?;
    let plan = std::fs::read_to_string(&args.plan)
        .with_context(|| format!("cannot read plan file {}", args.plan.display()))?;
    let view: PlanView = serde_json::from_str(&plan)
        .with_context(|| format!("{} is not a plan JSON", args.plan.display()))?;
    for path in gaswarm::export::write::write_all(dir, &view, &grid, geo.as_ref())? {
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}
