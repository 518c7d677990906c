//! The command line: `telar run` and the other commands, the examples,
//! and the frame fixture the viewer's test reads.

#[path = "../common/mod.rs"]
mod common;

mod frame_fixture;
mod mesh_cli;
mod replay_cli;
mod run_cli;
mod study_slices;
