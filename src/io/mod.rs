//! Bytes <-> domain types: extended XYZ trajectories, CSV series, JSON
//! summaries. Writers never leave a half-written record behind.

pub mod atomic;
pub mod csv;
pub mod xyz;
