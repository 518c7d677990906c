//! `telar equilibrium`: the rest shape of a spec without stepping to it.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use super::run_command::{EXIT_BAD_SPEC, load};
use crate::cloth::equilibrium::EquilibriumOptions;

/// Exit code when the solver stopped short of its tolerance.
pub const EXIT_NOT_CONVERGED: u8 = 4;

pub fn equilibrium(
    spec_path: &Path,
    out: PathBuf,
    tolerance: Option<f64>,
    max_iterations: u32,
) -> ExitCode {
    let (spec, params) = match load(spec_path) {
        Ok(x) => x,
        Err(code) => return code,
    };
    let opts = EquilibriumOptions {
        tolerance,
        max_iterations,
    };
    let (report, xyz) = match crate::batch::equilibrium_files::equilibrium(&spec, &params, &opts) {
        Ok(x) => x,
        Err(e) => {
            eprintln!("error: no rest shape for {}:", spec_path.display());
            for fe in &e.errors {
                let field = match fe.field.as_str() {
                    "tolerance" => "--tolerance",
                    "max_iterations" => "--max-iterations",
                    other => other,
                };
                eprintln!("  {field}: {}", fe.message);
            }
            return ExitCode::from(EXIT_BAD_SPEC);
        }
    };
    if let Err(e) = crate::batch::equilibrium_files::write(&out, &report, &xyz) {
        eprintln!("error: {e:#}");
        return ExitCode::FAILURE;
    }
    let e = &report.energy;
    eprintln!(
        "{}: {} Newton iterations ({} CG), largest force left {:.3e} N (tolerance {:.3e} N), in {:.3} s; energy {:.6e} J = elastic {:.6e} + gravitational {:.6e}; wrote {}",
        if report.converged {
            "converged"
        } else {
            "NOT converged"
        },
        report.iterations,
        report.cg_iterations,
        report.residual,
        report.tolerance,
        report.wall_time,
        e.total,
        e.elastic,
        e.gravitational,
        out.display()
    );
    if report.converged {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(EXIT_NOT_CONVERGED)
    }
}
