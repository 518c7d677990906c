//! `telar export`: the mesh caches of a finished run's folder (a `telar
//! run` output, or a recorded session's folder once it has ended).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use crate::batch::cache_export::{ExportError, export};
use crate::io::mesh_cache::formats_of;

use super::run_command::EXIT_BAD_SPEC;

/// Arguments of `telar export`.
#[derive(Debug, clap::Args)]
pub struct ExportArgs {
    /// The run's folder (summary.json, trajectory.xyz).
    pub run: PathBuf,
    /// Caches to write, comma-separated: usda, glb, obj (rest.obj, last.obj).
    #[arg(long, value_delimiter = ',', default_value = "usda,glb,obj")]
    pub format: Vec<String>,
    /// Also an OBJ of this frame (frame-N.obj; frames count from 0).
    #[arg(long)]
    pub frame: Option<usize>,
    /// Where to write (default: the run's folder).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub fn run(a: &ExportArgs) -> ExitCode {
    let formats = match formats_of(&a.format) {
        Ok(f) => f,
        Err(e) => {
            eprintln!("error: --format: {e}");
            return ExitCode::from(EXIT_BAD_SPEC);
        }
    };
    let out: &Path = a.out.as_deref().unwrap_or(&a.run);
    match export(&a.run, out, &formats, a.frame) {
        Ok(names) => {
            eprintln!("wrote {} into {}", names.join(", "), out.display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {}: {e:#}", a.run.display());
            if e.downcast_ref::<ExportError>().is_some() {
                ExitCode::from(EXIT_BAD_SPEC)
            } else {
                ExitCode::FAILURE
            }
        }
    }
}
