#!/usr/bin/env bash
# Bounded load test on loopback (see examples/load.rs): starts the gaswarm binary on a
# temporary data dir, submits 2,000 small missions from 50 concurrent clients while they
# poll status, checks every accepted job's plan, prints the figures and stops the server.
# Extra arguments go to the example: --jobs N --clients N --queue-capacity N --workers N.
set -euo pipefail
cd "$(dirname "$0")/.."

# The test profile (opt-level 3) shares its build with `cargo test`.
cargo build --locked --profile test --bin gaswarm --example load
export GASWARM_BIN="${GASWARM_BIN:-$PWD/target/debug/gaswarm}"
timeout 900 target/debug/examples/load "$@"
