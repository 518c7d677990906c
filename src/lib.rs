//! telar: mass-spring cloth simulation after Provot (1995).
//!
//! # Layout
//!
//! - [`cloth`]: the physics. Spec and validation, mesh, struct-of-arrays
//!   state, one file per force and per integrator, contact (obstacles and
//!   self-collision), observables, the simulation loop. Synchronous,
//!   deterministic, no I/O.
//! - [`io`]: extended XYZ trajectories, CSV series, atomic file writes.
//! - [`run`]: a batch run from a spec to an output folder.
//! - [`equilibrium`]: the rest shape of a spec, found by minimising its
//!   energy, as files.
//! - [`bench`]: the standard throughput workload and the reference program.
//! - [`session`]: sessions as actors: a worker thread per cloth, commands
//!   on a bounded channel, frames latest-wins, events, limits.
//! - [`server`]: axum routes under `/api/v1`, the WebSocket stream, errors,
//!   metrics, graceful shutdown.
//! - [`cli`]: the `telar` command line (`serve`, `run`, `validate`,
//!   `bench`, `load`, `healthcheck`).

pub mod bench;
pub mod cli;
pub mod cloth;
pub mod equilibrium;
pub mod io;
pub mod run;
pub mod server;
pub mod session;
pub mod study;
