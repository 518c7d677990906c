//! telar: mass-spring cloth simulation after Provot (1995).
//!
//! # Floors
//!
//! Each module may use the ones listed before it, never one after it
//! (`tests/layers.rs` checks; `ARCHITECTURE.md` is the map):
//!
//! - [`cloth`]: the physics. Spec and validation, mesh, struct-of-arrays
//!   state, one file per force and per integrator, contact, the rest-shape
//!   solver, observables, the simulation loop. Deterministic, no I/O.
//! - [`io`]: file formats: extended XYZ, CSV, the binary stream frame,
//!   JSON parsing with field paths, atomic writes, timestamps.
//! - [`batch`]: a run from a spec to an output folder; the rest shape as
//!   files.
//! - [`study`]: sweeps of batch runs, their aggregates, plots and reports.
//! - [`store`]: the run store, a catalogue of every session and study
//!   (SQLite in the data directory, or PostgreSQL shared by replicas).
//! - [`session`]: live sessions as actors (a worker thread per cloth,
//!   bounded commands, latest-wins frames) and study jobs, each with its
//!   limits.
//! - [`server`]: HTTP and WebSocket only: routes, guards, views, errors,
//!   the accept loop and shutdown.
//! - [`cli`]: the `telar` command line, one file per command.

pub mod batch;
pub mod cli;
pub mod cloth;
pub mod io;
pub mod server;
pub mod session;
pub mod store;
pub mod study;
