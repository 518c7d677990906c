//! Work that runs to its end without a server: a batch run from a spec to
//! an output folder, the rest shape of a spec as files, and the mesh
//! caches of a finished run's folder.

pub mod cache_export;
pub mod equilibrium_files;
pub mod run;
