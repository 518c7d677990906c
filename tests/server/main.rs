//! The service against a real server (spawned `telar serve`, or the app
//! in process on 127.0.0.1:0): the contract and `api/openapi.yaml`, bad
//! requests, cross-site protection, connections, live controls, replicas, studies,
//! equilibrium solves, the stream's frames and protocol, shutdown.

#[path = "../common/mod.rs"]
mod common;

mod auth;
mod bad_requests;
mod catalogue;
mod cluster_studies;
mod connections;
mod contract;
mod controls;
mod cross_site;
mod equilibrium;
mod kill;
mod meshes;
mod metrics;
mod openapi;
mod realtime_estimate;
mod replay;
mod replicas;
mod runs;
mod shutdown;
mod studies;
mod tls;
mod ws_frames;
mod ws_protocol;
