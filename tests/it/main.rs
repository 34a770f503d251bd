//! Integration tests: the real server on 127.0.0.1:0 with a temporary data dir, driven over
//! HTTP, every JSON answer validated against `openapi.yaml`.

mod connections;
mod contract;
mod crash;
mod deploy;
mod errors;
mod events;
mod export_memory;
mod exports;
mod fields;
mod full_disk;
mod hardening;
mod helpers;
mod jobs;
mod operations;
mod properties;
mod replicas;
mod restart;
mod startup;
mod stopping;
mod tenants;
mod web;
mod webhooks;
