//! The physics, checked as physics: analytic answers, orders of accuracy,
//! stability limits, energy books, determinism on grids that split across
//! threads, contact, tearing, the strain limit, the spec's checks and the
//! studies' findings. One binary, so the crate's tests link once.

#[path = "../common/mod.rs"]
mod common;

mod aero_wind;
mod analytic;
mod bdf2;
mod checkpoint;
mod contact;
mod contact_specs;
mod control;
mod determinism;
mod findings;
mod gusts;
mod implicit;
mod invalid_specs;
mod kernel;
mod mesh_stages;
mod meshes;
mod stability;
mod strain_limit;
mod studies;
mod tearing;
