# syntax=docker/dockerfile:1
# gaswarm: a locked release build on Debian bookworm, run on distroless cc-debian12 (the same
# glibc) as a non-root user. No Docker engine runs on the project's machines: CI lints this
# file (scripts/check-dockerfile.sh) and runs the same `cargo build --release --locked`.

FROM lukemathwalker/cargo-chef:latest-rust-1.95-slim-bookworm AS chef
WORKDIR /app

FROM chef AS planner
COPY . .
RUN cargo chef prepare --recipe-path recipe.json

FROM chef AS builder
COPY --from=planner /app/recipe.json recipe.json
# The dependencies alone, cached until Cargo.toml or Cargo.lock change.
RUN cargo chef cook --release --locked --recipe-path recipe.json
COPY . .
RUN cargo build --release --locked --bin gaswarm \
    && mkdir -p /skel/data

# Runtime: glibc and libgcc only, no shell, no package manager.
FROM gcr.io/distroless/cc-debian12:nonroot AS runtime
COPY --from=builder /app/target/release/gaswarm /usr/local/bin/gaswarm
COPY --from=builder --chown=65532:65532 /skel/data /data
ENV GASWARM_ADDR=0.0.0.0:8080 \
    GASWARM_DATA_DIR=/data \
    GASWARM_LOG_FORMAT=json \
    RUST_LOG=info
EXPOSE 8080
VOLUME ["/data"]
USER 65532:65532
# The server drains on SIGTERM: running jobs stop at their next generation and are requeued.
STOPSIGNAL SIGTERM
HEALTHCHECK --interval=30s --timeout=3s --start-period=5s --retries=3 \
    CMD ["/usr/local/bin/gaswarm", "healthcheck"]
ENTRYPOINT ["/usr/local/bin/gaswarm"]
CMD ["serve"]
