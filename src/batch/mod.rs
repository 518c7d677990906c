//! Work that runs to its end without a server: a batch run from a spec to
//! an output folder, and the rest shape of a spec as files.

pub mod equilibrium_files;
pub mod run;
