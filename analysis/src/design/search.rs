//! The gait design search: Levenberg-Marquardt on the controller's design freedom, each design's periodic gait found by the Newton search of its return map, the targets as hinge residuals.
//!
//! **Why this method.** A design is feasible when its periodic gait meets a handful of inequality
//! targets (flat-foot fraction, clearance, torso angle, stability, torques). Each target becomes a
//! residual `max(0, bound - value) / scale` (zero when met with its margin), and
//! Levenberg-Marquardt drives their sum of squares to zero over the design variables, with a
//! forward-difference Jacobian (one design per variable, evaluated in parallel). Every evaluation
//! finds the design's fixed point by the existing damped Newton search on the Poincare section
//! (warm-started from the last accepted fixed point, so a perturbed design converges in one or two
//! iterations), its eigenvalues, and one measured step ([`super::metrics`]). This nests the
//! periodicity condition instead of stacking it with the design variables (multiple shooting):
//! the return map and its Newton search exist and are tested, a design whose gait is lost is
//! simply a rejected step, and fourteen design variables need no NLP solver. A step that loses the
//! gait, or does not lower the cost, raises the damping.

use rayon::prelude::*;
use serde::Serialize;

use super::metrics::{measure_step, StepMetrics};
use crate::gait::{gait_newton, MAP_TOL};
use crate::inprocess::{InProcessMap, Law, ZohMap};
use crate::poincare::{find_limit_cycle, LimitCycle, NewtonOptions, ReturnMap};
use controller::gaits::{self, Gait};
use controller::ControllerParams;
use plant::Params;

/// Which FMU a design variable belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    Plant,
    Controller,
}

/// One design variable: its FMU variable name, bounds and the scale of one unit of the search.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct DesignVar {
    pub name: &'static str,
    pub side: Side,
    pub lo: f64,
    pub hi: f64,
    pub scale: f64,
}

const fn var(name: &'static str, side: Side, lo: f64, hi: f64, scale: f64) -> DesignVar {
    DesignVar { name, side, lo, hi, scale }
}

/// The design freedom: the ankle spring of the plant (eq 2), the torso and swing-foot set points
/// of eq 15, and the swing-leg loops of [`controller::swing`].
pub const FREEDOM: [DesignVar; 14] = [
    var("K0", Side::Plant, -60.0, 0.0, 5.0),
    var("KM", Side::Plant, 0.0, 100.0, 5.0),
    var("theta4d", Side::Controller, 1.31, 1.57, 0.02),
    var("theta6d", Side::Controller, -0.3, 0.3, 0.05),
    var("Kp_hip", Side::Controller, 50.0, 1000.0, 40.0),
    var("Kd_hip", Side::Controller, 1.0, 100.0, 4.0),
    var("hip_h", Side::Controller, 0.5, 5.0, 0.2),
    var("hip_c", Side::Controller, -0.5, 0.5, 0.03),
    var("hip_b", Side::Controller, 0.1, 0.8, 0.03),
    var("Kp_knee", Side::Controller, 10.0, 500.0, 15.0),
    var("Kd_knee", Side::Controller, 0.5, 50.0, 1.5),
    var("knee_flex", Side::Controller, -1.5, -0.1, 0.05),
    var("knee_switch", Side::Controller, 0.0, 0.8, 0.03),
    var("gc_toe", Side::Controller, 0.0, 1.0, 0.2),
];

/// The targets of a gait, each met with a margin by the search.
#[derive(Clone, Debug, Serialize)]
pub struct Targets {
    /// Least share of the step with the stance foot flat.
    pub flat_min: f64,
    /// Least swing clearance from 10 % of the step to the knee strike, m.
    pub clearance_min: f64,
    /// Range of the mean absolute torso angle, degrees.
    pub torso_min_deg: f64,
    pub torso_max_deg: f64,
    /// Largest modulus of the return map's eigenvalues.
    pub eig_max: f64,
    /// Largest |joint torque|, N m.
    pub torque_max: f64,
    /// Largest friction ratio `|F_t| / F_n` of a foot on the ground (the plant's `mu` is 0.8).
    pub friction_max: f64,
    /// The margin the search asks beyond each bound, as a fraction of its scale (1 = one scale).
    pub margin: f64,
    /// The loop the targets are measured on: the torques held over this communication step (the
    /// FMUs' zero-order hold, s), or `None` for the continuous loop.
    pub hold: Option<f64>,
    /// Other slopes the gait must walk (rad), with the gravity compensation set to each (the
    /// controller's `phi`; `phi0` stays the gait's slope): on each, a periodic gait with
    /// [`SLOPE_RESIDUALS`] met. Empty: the gait's own slope only.
    pub slopes: Vec<f64>,
}

impl Default for Targets {
    /// Issue 14's targets: flat >= 30 %, clearance >= 2 cm, torso 75-90 deg, |eig| <= 0.7, and
    /// the project's bounds: torques within 150 N m, friction ratio within 0.5 (a margin of 0.3
    /// to the plant's `mu = 0.8`, for other slopes and pushes); measured on the loop of the FMUs
    /// (the torques held over the default communication step, 1 ms).
    fn default() -> Self {
        Targets {
            flat_min: 0.30,
            clearance_min: 0.02,
            torso_min_deg: 75.0,
            torso_max_deg: 90.0,
            eig_max: 0.7,
            torque_max: 150.0,
            friction_max: 0.5,
            margin: 0.5,
            hold: Some(crate::walking::DEFAULT_STEP),
            slopes: Vec::new(),
        }
    }
}

/// The names of the residuals, in order.
pub const RESIDUALS: [&str; NRES] = [
    "flat_foot_fraction",
    "min_clearance",
    "torso_min",
    "torso_max",
    "max_abs_eigenvalue",
    "torque",
    "friction",
    "event_order",
];

/// Number of residuals on the gait's own slope.
pub const NRES: usize = 8;

/// The residuals on each of [`Targets::slopes`], named `NAME@DEG` in [`SearchResult::binding`]:
/// what walking there needs, with the margin of the gait's own slope: the stability and torque
/// bounds of the gait's slope, a friction ratio within [`SLOPE_FRICTION_MAX`] and a clearance of
/// at least [`SLOPE_CLEARANCE_MIN`] (the flat-foot fraction, torso range and event order are asked
/// on the gait's own slope only).
pub const SLOPE_RESIDUALS: [&str; 4] = ["max_abs_eigenvalue", "torque", "friction", "min_clearance"];

/// Scales of [`RESIDUALS`] (one unit of violation).
const SCALES: [f64; NRES] = [0.05, 0.005, 2.0, 2.0, 0.05, 10.0, 0.05, 1.0];

/// The friction ratio asked on the other slopes (0.1 below the plant's `mu`).
pub const SLOPE_FRICTION_MAX: f64 = 0.7;

/// The clearance asked on the other slopes, m (the swing foot must not scuff).
pub const SLOPE_CLEARANCE_MIN: f64 = 0.005;

impl Targets {
    /// The residuals of a gait on its own slope: each the violation of its bound plus margin, over
    /// its scale (0 met).
    pub fn residuals(&self, cycle: &LimitCycle, m: &StepMetrics) -> [f64; NRES] {
        let g = self.margin;
        let below = |v: f64, lo: f64, s: f64| ((lo + g * s - v) / s).max(0.0);
        let above = |v: f64, hi: f64, s: f64| ((v - hi + g * s) / s).max(0.0);
        let peak = m.peak_torque.iter().fold(0.0f64, |a, b| a.max(*b));
        let clear = if m.min_clearance.is_finite() { m.min_clearance } else { -0.1 };
        [
            below(m.flat_foot_fraction, self.flat_min, SCALES[0]),
            below(clear, self.clearance_min, SCALES[1]),
            below(m.torso_mean_deg, self.torso_min_deg, SCALES[2]),
            above(m.torso_mean_deg, self.torso_max_deg, SCALES[3]),
            above(cycle.max_abs_eigenvalue, self.eig_max, SCALES[4]),
            above(peak, self.torque_max, SCALES[5]),
            above(m.peak_friction, self.friction_max, SCALES[6]),
            if m.paper_event_order { 0.0 } else { 1.0 },
        ]
    }

    /// The residuals of [`SLOPE_RESIDUALS`] of a gait on another slope.
    pub fn slope_residuals(&self, cycle: &LimitCycle, m: &StepMetrics) -> [f64; 4] {
        let t = Targets { friction_max: SLOPE_FRICTION_MAX, clearance_min: SLOPE_CLEARANCE_MIN, ..self.clone() };
        let r = t.residuals(cycle, m);
        [r[4], r[5], r[6], r[1]]
    }

    /// The names of [`Evaluation::residuals`]: [`RESIDUALS`], then [`SLOPE_RESIDUALS`] for each
    /// of [`Targets::slopes`] as `NAME@DEG`.
    pub fn residual_names(&self) -> Vec<String> {
        let mut v: Vec<String> = RESIDUALS.iter().map(|s| s.to_string()).collect();
        for s in &self.slopes {
            v.extend(SLOPE_RESIDUALS.iter().map(|n| format!("{n}@{:.1}", s.to_degrees())));
        }
        v
    }

    /// Whether a gait meets every bound on its own slope (without the margin).
    pub fn met(&self, cycle: &LimitCycle, m: &StepMetrics) -> bool {
        Targets { margin: 0.0, ..self.clone() }.residuals(cycle, m).iter().all(|r| *r == 0.0) && m.failure.is_none()
    }

    /// Whether an evaluation meets every bound on every slope (without the margin).
    pub fn met_everywhere(&self, e: &Evaluation) -> bool {
        let t = Targets { margin: 0.0, ..self.clone() };
        t.met(&e.cycle, &e.metrics) && e.others.iter().all(|o| t.slope_residuals(&o.cycle, &o.metrics) == [0.0; 4])
    }
}

/// A design: the values of [`FREEDOM`] applied to a base gait.
#[derive(Clone, Debug, Serialize)]
pub struct Design {
    pub values: Vec<f64>,
}

impl Design {
    /// The base gait's values of [`FREEDOM`].
    pub fn of(g: &Gait) -> Result<Design, String> {
        let (p, c) = params(g)?;
        let values = FREEDOM
            .iter()
            .map(|v| match v.side {
                Side::Plant => gaits::get_plant(&p, v.name),
                Side::Controller => gaits::get_controller(&c, v.name),
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Design { values })
    }

    /// The plant and controller parameters of this design over the base gait `g`.
    pub fn params(&self, g: &Gait) -> Result<(Params, ControllerParams), String> {
        let (mut p, mut c) = params(g)?;
        for (v, x) in FREEDOM.iter().zip(&self.values) {
            match v.side {
                Side::Plant => gaits::set_plant(&mut p, v.name, *x)?,
                Side::Controller => gaits::set_controller(&mut c, v.name, *x)?,
            }
        }
        c.model = Params { phi: c.model.phi, ..p.clone() };
        Ok((p, c))
    }

    /// This design as a named gait with its fixed point.
    pub fn gait(&self, base: &Gait, name: &str, description: &str, x: [f64; 12]) -> Gait {
        let mut plant = Vec::new();
        let mut controller = Vec::new();
        for (v, x) in FREEDOM.iter().zip(&self.values) {
            match v.side {
                Side::Plant => plant.push((v.name.to_string(), *x)),
                Side::Controller => controller.push((v.name.to_string(), *x)),
            }
        }
        // the base's other values stay
        for (n, x) in &base.plant {
            if !plant.iter().any(|(m, _)| m == n) {
                plant.push((n.clone(), *x));
            }
        }
        for (n, x) in &base.controller {
            if !controller.iter().any(|(m, _)| m == n) {
                controller.push((n.clone(), *x));
            }
        }
        Gait {
            name: name.into(),
            description: description.into(),
            slope: base.slope,
            plant,
            controller,
            // the hybrid controller's settings of the base gait: its designs are made for its cycle
            hybrid: base.hybrid.clone(),
            fixed_point: x,
            design: serde_json::Value::Null,
        }
    }
}

fn params(g: &Gait) -> Result<(Params, ControllerParams), String> {
    Ok((g.plant_params().map_err(|e| e.0)?, g.controller_params().map_err(|e| e.0)?))
}

/// A design's periodic gait on one of [`Targets::slopes`].
#[derive(Clone, Debug, Serialize)]
pub struct SlopeEvaluation {
    /// The slope, rad.
    pub slope: f64,
    pub cycle: LimitCycle,
    pub metrics: StepMetrics,
}

/// A design's periodic gait and its measures.
#[derive(Clone, Debug, Serialize)]
pub struct Evaluation {
    pub cycle: LimitCycle,
    pub metrics: StepMetrics,
    /// [`Targets::residual_names`], in order.
    pub residuals: Vec<f64>,
    /// Sum of the squared residuals.
    pub cost: f64,
    /// The gait on each of [`Targets::slopes`], in order.
    pub others: Vec<SlopeEvaluation>,
}

impl Evaluation {
    /// The fixed points, the gait's slope first, then [`Targets::slopes`]: the warm starts of the
    /// next evaluation.
    pub fn starts(&self) -> Vec<[f64; 12]> {
        std::iter::once(self.cycle.fixed_point).chain(self.others.iter().map(|o| o.cycle.fixed_point)).collect()
    }
}

/// Finds the periodic gait of `design` from `x0` (on every slope of the targets) and measures it.
pub fn evaluate(
    base: &Gait,
    design: &Design,
    x0: &[f64; 12],
    targets: &Targets,
    newton: &NewtonOptions,
) -> Result<Evaluation, String> {
    evaluate_from(base, design, &vec![*x0; 1 + targets.slopes.len()], targets, newton)
}

/// [`evaluate`] with one start per slope (the gait's own, then [`Targets::slopes`]).
pub fn evaluate_from(
    base: &Gait,
    design: &Design,
    starts: &[[f64; 12]],
    targets: &Targets,
    newton: &NewtonOptions,
) -> Result<Evaluation, String> {
    let (p, c) = design.params(base)?;
    let one = |p: &Params, c: &ControllerParams, x0: &[f64; 12]| -> Result<(LimitCycle, StepMetrics), String> {
        let cycle = find_limit_cycle(&mut *return_map(p, c, targets.hold), *x0, newton)?;
        let metrics = measure_step(p, &Law::new(c.clone()), &cycle.fixed_point, MAP_TOL, targets.hold);
        if let Some(f) = &metrics.failure {
            return Err(format!("the gait's step fails: {f}"));
        }
        Ok((cycle, metrics))
    };
    let (cycle, metrics) = one(&p, &c, &starts[0])?;
    let mut residuals = targets.residuals(&cycle, &metrics).to_vec();
    let mut others = Vec::new();
    for (k, &slope) in targets.slopes.iter().enumerate() {
        let (ps, cs) = on_slope(&p, &c, slope);
        let (cy, m) = one(&ps, &cs, &starts[1 + k]).map_err(|e| format!("on {:.2} deg: {e}", slope.to_degrees()))?;
        residuals.extend(targets.slope_residuals(&cy, &m));
        others.push(SlopeEvaluation { slope, cycle: cy, metrics: m });
    }
    let cost = residuals.iter().map(|r| r * r).sum();
    Ok(Evaluation { cycle, metrics, residuals, cost, others })
}

/// Options of [`search`].
#[derive(Clone, Debug)]
pub struct SearchOptions {
    pub max_iter: usize,
    /// Forward-difference step, in units of each variable's scale.
    pub fd_step: f64,
    /// Initial Levenberg-Marquardt damping.
    pub lambda: f64,
    /// Largest step, in scale units (max norm).
    pub max_step: f64,
    /// Print each iteration to stderr.
    pub verbose: bool,
}

impl Default for SearchOptions {
    fn default() -> Self {
        SearchOptions { max_iter: 100, fd_step: 0.02, lambda: 1e-2, max_step: 1.0, verbose: false }
    }
}

/// One accepted iterate of the search.
#[derive(Clone, Debug, Serialize)]
pub struct Iterate {
    pub iteration: usize,
    pub cost: f64,
    pub residuals: Vec<f64>,
    pub lambda: f64,
}

/// The result of [`search`].
#[derive(Clone, Debug, Serialize)]
pub struct SearchResult {
    pub design: Design,
    pub best: Evaluation,
    /// Every bound met (without the margin).
    pub feasible: bool,
    /// The residuals still nonzero at the end (with the margin), by name: what binds.
    pub binding: Vec<String>,
    pub iterations: usize,
    /// Designs evaluated (each a Newton search for its gait).
    pub evaluations: usize,
    pub wall_time_s: f64,
    pub history: Vec<Iterate>,
}

/// Levenberg-Marquardt on [`FREEDOM`] from the base gait `base` (its design values and fixed
/// point; see the module documentation). Stops when every residual is zero (every target met
/// with its margin), when the damping grows past use, or after `max_iter` iterations.
pub fn search(base: &Gait, start: &Design, targets: &Targets, opts: &SearchOptions) -> Result<SearchResult, String> {
    let clock = std::time::Instant::now();
    let newton = NewtonOptions { accuracy_check: false, max_iter: 12, ..gait_newton() };
    let n = FREEDOM.len();
    let mut evaluations = 0;
    let mut design = start.clone();
    clamp(&mut design);
    let starts = settled_starts(base, &design, targets)?;
    let mut best = evaluate_from(base, &design, &starts, targets, &newton)
        .map_err(|e| format!("the start design has no periodic gait: {e}"))?;
    evaluations += 1;
    let nres = best.residuals.len();
    let mut lambda = opts.lambda;
    let mut history = vec![Iterate { iteration: 0, cost: best.cost, residuals: best.residuals.clone(), lambda }];
    let mut it = 0;
    if opts.verbose {
        eprintln!("design it 0: cost {:.4e} {:?}", best.cost, best.residuals);
    }
    while best.cost > 0.0 && it < opts.max_iter && lambda < 1e8 {
        it += 1;
        // forward-difference Jacobian, one design per variable, in parallel
        let x0 = best.starts();
        let cols: Vec<Option<Vec<f64>>> = (0..n)
            .into_par_iter()
            .map(|k| {
                let mut d = design.clone();
                let v = &FREEDOM[k];
                let mut h = opts.fd_step * v.scale;
                if d.values[k] + h > v.hi {
                    h = -h;
                }
                d.values[k] += h;
                // the event order (the last residual) is a 0/1 test: kept by the acceptance, not the slope
                evaluate_from(base, &d, &x0, targets, &newton).ok().map(|e| {
                    (0..nres)
                        .map(|i| if i == NRES - 1 { 0.0 } else { (e.residuals[i] - best.residuals[i]) / (h / v.scale) })
                        .collect()
                })
            })
            .collect();
        evaluations += n;
        // the normal equations in scale units; a variable whose perturbation lost the gait is held
        let jt_j = |i: usize, j: usize| -> f64 {
            match (&cols[i], &cols[j]) {
                (Some(a), Some(b)) => (0..nres).map(|r| a[r] * b[r]).sum(),
                _ => 0.0,
            }
        };
        let jt_r: Vec<f64> = (0..n)
            .map(|i| cols[i].as_ref().map(|a| (0..nres).map(|r| a[r] * best.residuals[r]).sum()).unwrap_or(0.0))
            .collect();
        let mut accepted = false;
        while !accepted && lambda < 1e8 {
            let a = nalgebra::DMatrix::from_fn(n, n, |i, j| {
                let v = jt_j(i, j);
                if i == j {
                    v + lambda * (v + 1.0)
                } else {
                    v
                }
            });
            let b = nalgebra::DVector::from_iterator(n, jt_r.iter().map(|v| -v));
            let Some(du) = a.cholesky().map(|c| c.solve(&b)) else {
                lambda *= 10.0;
                continue;
            };
            let norm = du.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let f = if norm > opts.max_step { opts.max_step / norm } else { 1.0 };
            let mut trial = design.clone();
            for k in 0..n {
                trial.values[k] += f * du[k] * FREEDOM[k].scale;
            }
            clamp(&mut trial);
            evaluations += 1;
            match evaluate_from(base, &trial, &x0, targets, &newton) {
                Ok(e) if e.cost < best.cost => {
                    design = trial;
                    best = e;
                    lambda = (lambda / 3.0).max(1e-6);
                    accepted = true;
                }
                _ => lambda *= 4.0,
            }
        }
        history.push(Iterate { iteration: it, cost: best.cost, residuals: best.residuals.clone(), lambda });
        if opts.verbose {
            eprintln!(
                "design it {it}: cost {:.4e}, lambda {lambda:.1e}, {:?} (flat {:.3}, clearance {:.4} m, torso {:.1} deg, |eig| {:.3})",
                best.cost,
                best.residuals,
                best.metrics.flat_foot_fraction,
                best.metrics.min_clearance,
                best.metrics.torso_mean_deg,
                best.cycle.max_abs_eigenvalue
            );
        }
    }
    // the final gait with the eigenvalue accuracy check
    let (p, c) = design.params(base)?;
    best.cycle = find_limit_cycle(&mut *return_map(&p, &c, targets.hold), best.cycle.fixed_point, &gait_newton())?;
    evaluations += 1;
    for o in best.others.iter_mut() {
        let (ps, cs) = on_slope(&p, &c, o.slope);
        o.cycle = find_limit_cycle(&mut *return_map(&ps, &cs, targets.hold), o.cycle.fixed_point, &gait_newton())?;
    }
    evaluations += 1;
    let feasible = targets.met_everywhere(&best);
    let binding =
        targets.residual_names().into_iter().zip(&best.residuals).filter(|(_, r)| **r > 0.0).map(|(n, _)| n).collect();
    Ok(SearchResult {
        design,
        best,
        feasible,
        binding,
        iterations: it,
        evaluations,
        wall_time_s: clock.elapsed().as_secs_f64(),
        history,
    })
}

/// The plant on `slope` and the controller told it (its `phi`; `phi0` stays the gait's slope, so
/// the gravity compensation acts).
fn on_slope(p: &Params, c: &ControllerParams, slope: f64) -> (Params, ControllerParams) {
    (Params { phi: slope, ..p.clone() }, ControllerParams { phi: slope, ..c.clone() })
}

/// Steps walked from the gait's fixed point on each other slope before its Newton search starts.
pub const SETTLE_STEPS: usize = 40;

/// The starts of the first evaluation: the base gait's fixed point on its slope, and on each of
/// [`Targets::slopes`] the state after [`SETTLE_STEPS`] steps walked from it there (the fixed
/// point itself if the walk falls).
fn settled_starts(base: &Gait, design: &Design, targets: &Targets) -> Result<Vec<[f64; 12]>, String> {
    let (p, c) = design.params(base)?;
    let mut v = vec![base.fixed_point];
    for &slope in &targets.slopes {
        let (ps, cs) = on_slope(&p, &c, slope);
        let walk = match targets.hold {
            None => crate::inprocess::simulate_inprocess(&ps, &cs, &base.fixed_point, SETTLE_STEPS, MAP_TOL),
            Some(dt) => crate::inprocess::simulate_zoh(&ps, &cs, &base.fixed_point, SETTLE_STEPS, MAP_TOL, dt),
        };
        v.push(walk.ok().and_then(|w| w.records.last().map(|r| r.x)).unwrap_or(base.fixed_point));
    }
    Ok(v)
}

/// The in-process return map of the loop the targets are measured on.
pub fn return_map(p: &Params, c: &ControllerParams, hold: Option<f64>) -> Box<dyn ReturnMap> {
    match hold {
        None => Box::new(InProcessMap::new(p.clone(), c.clone(), MAP_TOL)),
        Some(dt) => Box::new(ZohMap { plant: p.clone(), ctrl: c.clone(), tol: MAP_TOL, dt }),
    }
}

fn clamp(d: &mut Design) {
    for (v, x) in FREEDOM.iter().zip(d.values.iter_mut()) {
        *x = x.clamp(v.lo, v.hi);
    }
}
