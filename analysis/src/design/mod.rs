//! Gait design: the measures of a gait's step ([`metrics`]) and the search for a gait with margins.

pub mod metrics;

pub use metrics::{measure_step, StepMetrics};
pub mod search;

pub use search::{evaluate, search, Design, SearchOptions, SearchResult, Targets, FREEDOM};

use controller::gaits::Gait;

/// Loads a gait by name (compiled in) or from a gait file (a path ending in `.json`).
pub fn load_gait(name_or_path: &str) -> Result<Gait, String> {
    if name_or_path.ends_with(".json") {
        let text = std::fs::read_to_string(name_or_path).map_err(|e| format!("{name_or_path}: {e}"))?;
        Gait::from_json(&text).map_err(|e| format!("{name_or_path}: {e}"))
    } else {
        controller::gaits::builtin(name_or_path).map_err(|e| e.0)
    }
}

/// Runs the design search from `base` and returns the result as the gait `name`, with the search's
/// record in its `design` object (`command` says how to regenerate it).
pub fn design_gait(
    base: &Gait,
    name: &str,
    description: &str,
    targets: &Targets,
    opts: &SearchOptions,
    command: &str,
) -> Result<(Gait, SearchResult), String> {
    let start = Design::of(base)?;
    let r = search(base, &start, targets, opts)?;
    let mut g = r.design.gait(base, name, description, r.best.cycle.fixed_point);
    g.design = serde_json::json!({
        "command": command,
        "from": base.name,
        "targets": targets,
        "feasible": r.feasible,
        "binding": r.binding,
        "iterations": r.iterations,
        "evaluations": r.evaluations,
        "period": r.best.cycle.period,
        "step_length": r.best.cycle.step_length,
        "max_abs_eigenvalue": r.best.cycle.max_abs_eigenvalue,
        "eigenvalues": r.best.cycle.eigenvalues,
        "metrics": r.best.metrics,
        "slopes": r.best.others.iter().map(|o| serde_json::json!({
            "slope_deg": o.slope.to_degrees(),
            "period": o.cycle.period,
            "step_length": o.cycle.step_length,
            "max_abs_eigenvalue": o.cycle.max_abs_eigenvalue,
            "fixed_point": o.cycle.fixed_point,
            "metrics": o.metrics,
        })).collect::<Vec<_>>(),
    });
    // the file must load as it is written
    Gait::from_json(&serde_json::to_string(&g).map_err(|e| e.to_string())?).map_err(|e| e.0)?;
    Ok((g, r))
}
