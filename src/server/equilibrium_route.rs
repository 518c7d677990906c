//! `POST /api/v1/equilibrium`: the rest shape of a spec, solved off the
//! request threads as a bounded job (see [`super::solves`]). The solve
//! stops when its client goes away, at `--equilibrium-timeout` (answered
//! with the shape so far, `"stopped": "time_limit"`) and at shutdown.

use std::sync::Arc;

use axum::Json;
use axum::extract::State;
use axum::http::StatusCode;
use serde::Deserialize;
use serde_json::Value;

use super::json_body::ApiJson;
use super::{ApiError, AppState};
use crate::cloth::equilibrium::{DEFAULT_MAX_ITERATIONS, EquilibriumOptions};
use crate::session::solves::{Cancel, Refused, StopReason};

/// The body of `POST /api/v1/equilibrium`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct EquilibriumBody {
    spec: crate::cloth::ClothSpec,
    #[serde(default)]
    tolerance: Option<f64>,
    #[serde(default = "default_iterations")]
    max_iterations: u32,
}

fn default_iterations() -> u32 {
    DEFAULT_MAX_ITERATIONS
}

/// Sets the cancel flag when dropped armed: the handler's future is
/// dropped when its client closes the connection.
struct StopOnDrop(Option<Arc<Cancel>>);

impl Drop for StopOnDrop {
    fn drop(&mut self) {
        if let Some(c) = self.0.take() {
            c.stop(StopReason::ClientGone);
        }
    }
}

/// The rest shape of a spec: the report of `equilibrium.json` and the
/// shape as one extended XYZ frame (`xyz`).
pub(super) async fn equilibrium(
    State(state): State<AppState>,
    ApiJson(b): ApiJson<EquilibriumBody>,
) -> Result<Json<Value>, ApiError> {
    let params = crate::cloth::Params::from_spec(&b.spec)
        .map_err(|e| ApiError::invalid_spec(&e, "spec."))?;
    let limit = state.registry.limits.max_particles_per_session;
    if params.particles() > limit {
        return Err(ApiError::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            "invalid_value",
            format!(
                "spec.grid: {} x {} = {} particles is more than this server's limit of {limit}",
                params.nx,
                params.ny,
                params.particles()
            ),
        )
        .with_field("spec.grid"));
    }
    let opts = EquilibriumOptions {
        tolerance: b.tolerance,
        max_iterations: b.max_iterations,
    };
    let slot = state.solves.start().map_err(|r| match r {
        Refused::Busy(max) => ApiError::new(
            StatusCode::TOO_MANY_REQUESTS,
            "limit_reached",
            format!(
                "{max} equilibrium solves are running, this server's limit \
                 (--max-equilibrium-solves); try again when one ends"
            ),
        ),
        Refused::ShuttingDown => shutting_down(),
    })?;
    let cancel = Arc::clone(&slot.cancel);
    let mut on_drop = StopOnDrop(Some(Arc::clone(&cancel)));
    let flag = cancel.flag();
    let spec = b.spec;
    // The thread keeps the slot: the place frees when the core does.
    let mut job = tokio::task::spawn_blocking(move || {
        let _slot = slot;
        crate::batch::equilibrium_files::equilibrium_until(&spec, &params, &opts, &flag)
    });
    let timeout = state.registry.limits.equilibrium_timeout;
    let joined = match tokio::time::timeout(timeout, &mut job).await {
        Ok(j) => j,
        Err(_) => {
            cancel.stop(StopReason::TimeLimit);
            job.await
        }
    };
    on_drop.0 = None;
    let solved = joined.map_err(|e| {
        ApiError::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            "internal",
            format!("the solve failed: {e}"),
        )
    })?;
    let (report, xyz) = solved.map_err(|e| {
        // Options are fields of the body, the rest of the spec.
        let prefix = match e.first().field.as_str() {
            "tolerance" | "max_iterations" => "",
            _ => "spec.",
        };
        ApiError::invalid_spec(&e, prefix)
    })?;
    let stopped = cancel.reason().filter(|_| report.cancelled);
    if stopped == Some(StopReason::Shutdown) {
        return Err(shutting_down());
    }
    let mut v = serde_json::to_value(report)
        .map_err(|e| ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, "internal", e.to_string()))?;
    if let Some(why) = stopped {
        v["stopped"] = serde_json::to_value(why).unwrap_or(Value::Null);
    }
    v["xyz"] = Value::String(xyz);
    Ok(Json(v))
}

fn shutting_down() -> ApiError {
    ApiError::new(
        StatusCode::SERVICE_UNAVAILABLE,
        "shutting_down",
        "the server is shutting down",
    )
}
