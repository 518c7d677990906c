//! The physics: synchronous, deterministic, no I/O.
//!
//! `spec` (what a user writes) -> `params` (checked) -> `mesh` (structure)
//! -> `sim` (state + `forces` + `integrators`) -> `observe` (what is measured).

pub mod checker;
pub mod checkpoint;
pub mod contact;
pub mod equilibrium;
pub mod forces;
pub mod integrators;
pub mod linsolve;
pub mod mesh;
pub mod observe;
pub mod par;
pub mod params;
pub mod shape;
pub mod sim;
pub mod slice;
pub mod spec;
pub mod stability;
pub mod state;
pub mod strain_limit;
pub mod tearing;
mod validate;

pub use observe::{Observables, Observer, RestDetector};
pub use params::{Params, SpecError};
pub use sim::{SimError, Simulation};
pub use slice::Slicer;
pub use spec::ClothSpec;
