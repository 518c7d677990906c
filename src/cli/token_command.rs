//! `telar token create | list | revoke`: the API tokens of `telar serve
//! --auth tokens`, kept (hashed) in the run catalogue of `--data-dir` or
//! `--database`, the same one the server reads.

use std::process::ExitCode;

use clap::{Args, Subcommand};

use crate::store::{Quotas, Store};

#[derive(Debug, Args)]
pub struct TokenArgs {
    #[command(flatten)]
    pub data: super::data_args::DataArgs,
    #[command(subcommand)]
    pub action: TokenAction,
}

#[derive(Debug, Subcommand)]
pub enum TokenAction {
    /// Make a token and print it, once (only its hash is kept).
    Create {
        /// A name for the people who read `telar token list`.
        #[arg(long)]
        name: String,
        /// May see and manage every run, not only its own.
        #[arg(long)]
        admin: bool,
        /// At most this many live sessions.
        #[arg(long)]
        max_sessions: Option<u64>,
        /// At most this many particles over its live sessions.
        #[arg(long)]
        max_particles: Option<u64>,
        /// At most this many studies running.
        #[arg(long)]
        max_studies: Option<u64>,
        /// At most this many bytes of files kept by its runs.
        #[arg(long)]
        max_stored_bytes: Option<u64>,
    },
    /// The tokens: id, name, admin, quotas, created, revoked (never a
    /// token's value).
    List,
    /// Refuse a token from now on.
    Revoke {
        /// The token's id (`t3`), as `list` shows it.
        id: String,
    },
}

fn open(args: &super::data_args::DataArgs) -> Result<Store, String> {
    let db = args.database().map_err(|e| e.to_string())?;
    if let Err(e) = std::fs::create_dir_all(&args.data_dir) {
        return Err(format!("{}: {e}", args.data_dir.display()));
    }
    Store::open(&db, &args.data_dir).map_err(|e| format!("the catalogue: {e}"))
}

pub fn token(args: TokenArgs) -> ExitCode {
    let store = match open(&args.data) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("telar token: {e}");
            return ExitCode::from(2);
        }
    };
    let result = match args.action {
        TokenAction::Create {
            name,
            admin,
            max_sessions,
            max_particles,
            max_studies,
            max_stored_bytes,
        } => {
            let quotas = Quotas {
                max_sessions,
                max_particles,
                max_studies,
                max_stored_bytes,
            };
            store.create_token(&name, admin, quotas).map(|(token, r)| {
                eprintln!(
                    "token {} ({}{}); it is shown this once, keep it:",
                    r.id,
                    r.name,
                    if r.admin { ", admin" } else { "" }
                );
                println!("{token}");
            })
        }
        TokenAction::List => store.tokens().map(|all| {
            for t in all {
                println!(
                    "{}",
                    serde_json::to_string(&t).unwrap_or_else(|_| t.id.clone())
                );
            }
        }),
        TokenAction::Revoke { id } => match store.revoke_token(&id) {
            Ok(true) => {
                eprintln!("token {id} revoked");
                Ok(())
            }
            Ok(false) => {
                eprintln!("telar token: no token {id} that is not revoked already");
                return ExitCode::from(1);
            }
            Err(e) => Err(e),
        },
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("telar token: {e}");
            ExitCode::FAILURE
        }
    }
}
