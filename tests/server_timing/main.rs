//! Server tests that measure wall-clock pace or a process's CPU time. They
//! run one at a time (each holds `common::SERIAL`), so that no other test
//! of this binary takes the cores they measure.

#[path = "../common/mod.rs"]
mod common;

mod equilibrium_jobs;
mod stop;
mod stream;
mod ws_slow;
