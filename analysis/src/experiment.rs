//! The paper's experiments with the hybrid controller (sections 4.2-4.3) and a basin study, run
//! with the in-process zero-order-hold loop ([`crate::hybrid_loop`]) at the FMUs' communication
//! step.
//!
//! * **Zero velocity** ([`zero_velocity`]): from the standing state of section 4.2 (`q2 = -1.3`,
//!   the notes' sign fix; all rates zero). The hybrid controller starts with its start mode
//!   ([`controller::start`]), which needs the rear foot as the stance foot: it runs from the same
//!   physical state relabelled ([`zero_velocity_rear_stance`]). PD + gravity compensation alone (the
//!   paper's PD law, eq. 15-18, with the gait's swing-leg loops) runs from the paper's labels
//!   ([`ZERO_VELOCITY_X0`], the front foot the stance foot) and, for a fair comparison, from the
//!   relabelled state too.
//! * **Disturbance** ([`disturbance`]): from the limit cycle's fixed point, with the torques of
//!   eq. 28 ([`Eq28`]) on joints 2-6.
//! * **Basin** ([`basin`]): a grid of perturbations of the fixed point, the fraction that
//!   converges with each controller.
//!
//! **Convergence.** `e_n = max_i |x_n[i] - x*[i]|` over the 12 entries of the state just after
//! the `n`-th step (its ground collision, or its leg swap out of double support) against the fixed
//! point `x*`. A leg swap with no foot moved before it (the start mode's lift-off from rest) is not
//! a step ([`LoopRun::records`]). A run has *converged* when it walked
//! all its steps and `e_n <` [`ON_CYCLE_TOL`] for the last one; `steps_to_converge` is the first
//! `n` from which every `e_m`, `m >= n`, stays below [`ON_CYCLE_TOL`].

use std::f64::consts::PI;
use std::sync::Arc;

use controller::cycle::LimitCycleSamples;
use controller::hinf::HinfSchedule;
use controller::hybrid::{HybridController, HybridParams, SupervisorState};
use controller::{ControllerParams, WalkingController};
use plant::Params;
use serde::Serialize;

use crate::hybrid_loop::{run_zoh, Hybrid, LoopRun, PdOnly, ZohLaw};
use crate::inprocess::ZohMap;
use crate::poincare::find_limit_cycle;
use cosim::Recording;

/// Section 4.2's initial state, "the legs close to the normal to the ground surface and the feet
/// parallel to it", zero rates: `q1 = pi`, `q2 = -1.3` (the printed `+1.3` is a sign typo, see
/// the notes), `q3 = -0.6`, and the printed `q4 = -3.68`, `q6 = 1.84` taken exactly as what they
/// round: `q4 = -2 (pi - 1.3)` (legs symmetric about the normal) and `q6 = pi - 1.3` (swing foot
/// flat). As printed, the swing heel would start 0.68 mm below the ground.
pub const ZERO_VELOCITY_X0: [f64; 12] =
    [PI, -1.3, -0.6, -2.0 * (PI - 1.3), 0.0, PI - 1.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];

/// [`ZERO_VELOCITY_X0`] relabelled (eq. 13-14, [`plant::impact::relabel`]): the same physical
/// state with the rear foot as the stance foot (the base of `q`) and the front foot as the other
/// foot, the start mode's labels.
pub fn zero_velocity_rear_stance() -> [f64; 12] {
    let q: [f64; 6] = std::array::from_fn(|i| ZERO_VELOCITY_X0[i]);
    let (q, qd) = plant::impact::relabel(&q, &[0.0; 6]);
    std::array::from_fn(|i| if i < 6 { q[i] } else { qd[i - 6] })
}

/// [`BUILTIN_CYCLE`] if it was made with the gait's controller parameters (`lean-back`'s), for
/// [`Setup::for_gait`]; `None` for another gait (its cycle is then found in process).
pub fn builtin_cycle_for(gait: &controller::gaits::Gait) -> Result<Option<&'static str>, String> {
    let ctrl = gait.controller_params().map_err(|e| e.0)?;
    let builtin = LimitCycleSamples::from_json(BUILTIN_CYCLE).map_err(|e| e.0)?;
    Ok(builtin.check_made_with(&ctrl).is_ok().then_some(BUILTIN_CYCLE))
}

/// The sample interval of cycle samples found in process, s (that of the built-in file).
pub const CYCLE_SAMPLE_INTERVAL: f64 = 0.005;

/// A post-collision state within this (max-norm, rad and rad/s) of the fixed point is on the cycle.
pub const ON_CYCLE_TOL: f64 = 1e-2;

/// The paper's gains (identity weights at the lean-back gait), which the controller FMU carries
/// (`controller/resources/hinf_gains.json`), built in.
pub const BUILTIN_GAINS: &str = include_str!("../../controller/resources/hinf_gains.json");

/// The per-gait gains the controller FMU carries (`controller/resources/gains/`), built in, by gait.
pub const BUILTIN_GAIT_GAINS: &[(&str, &str)] =
    &[("upright", include_str!("../../controller/resources/gains/upright.json"))];

/// The built-in gains for `gait`: its own design if there is one, else the paper's.
pub fn builtin_gains_for(gait: &controller::gaits::Gait) -> &'static str {
    BUILTIN_GAIT_GAINS.iter().find(|(n, _)| *n == gait.name).map_or(BUILTIN_GAINS, |(_, g)| g)
}
/// The limit-cycle samples the controller FMU carries (`controller/resources/`), built in.
pub const BUILTIN_CYCLE: &str = include_str!("../../controller/resources/limit_cycle.json");

/// The disturbance torques of eq. 28 (N m) on joints 2-6: `a_i exp(-(t - t_f)^2 / (2 sigma^2))
/// sin(w_i t)`, amplitudes `0.24, 0.18, 0.12, 0.012, 0.012`, `w = 7.2 pi, 5.4 pi, 3.6 pi, 3.6 pi,
/// 3.6 pi` rad/s (the two misprinted rows take the regular form). `sigma` is not given in the
/// paper (default 0.05 s); `scale` multiplies every amplitude (for studies of the margin).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Eq28 {
    /// Time of the peak, s (paper 0.1).
    pub t_f: f64,
    /// Width of the Gaussian envelope, s.
    pub sigma: f64,
    /// Factor on the amplitudes.
    pub scale: f64,
}

impl Default for Eq28 {
    fn default() -> Self {
        Eq28 { t_f: 0.1, sigma: 0.05, scale: 1.0 }
    }
}

/// Amplitudes of eq. 28, N m.
pub const EQ28_AMPLITUDE: [f64; 6] = [0.0, 0.24, 0.18, 0.12, 0.012, 0.012];
/// Angular frequencies of eq. 28, rad/s.
pub const EQ28_OMEGA: [f64; 6] = [0.0, 7.2 * PI, 5.4 * PI, 3.6 * PI, 3.6 * PI, 3.6 * PI];

impl Eq28 {
    /// `d(t)`.
    pub fn at(&self, t: f64) -> [f64; 6] {
        let env = (-(t - self.t_f).powi(2) / (2.0 * self.sigma * self.sigma)).exp();
        std::array::from_fn(|i| self.scale * EQ28_AMPLITUDE[i] * env * (EQ28_OMEGA[i] * t).sin())
    }
}

/// Everything an experiment needs.
#[derive(Clone, Debug)]
pub struct Setup {
    pub plant: Params,
    pub controller: ControllerParams,
    pub hybrid: HybridParams,
    pub gains: Arc<HinfSchedule>,
    pub cycle: Arc<LimitCycleSamples>,
    /// Communication step, s.
    pub dt: f64,
    /// Steps walked per run.
    pub n_steps: usize,
    /// Integrator tolerance.
    pub tol: f64,
    /// The fixed point ([`Setup::fixed_point`]).
    pub x_star: [f64; 12],
}

impl Setup {
    /// The gait's plant and controller parameters, the built-in gains and cycle samples, 1 ms
    /// steps, 10 steps per run.
    pub fn builtin() -> Result<Setup, String> {
        Setup::with(BUILTIN_GAINS, BUILTIN_CYCLE)
    }

    /// As [`Setup::builtin`] with these gains and cycle files (JSON text).
    pub fn with(gains: &str, cycle: &str) -> Result<Setup, String> {
        let cycle = LimitCycleSamples::from_json(cycle).map_err(|e| e.to_string())?;
        Setup::of(gains, plant::Params::walking_preset(), controller::ControllerParams::default(), cycle)
    }

    /// The named gait's plant and controller parameters with these gains, at communication step
    /// `dt`; its cycle samples from `cycle` (JSON text: [`BUILTIN_CYCLE`] if it was made with the
    /// gait's controller parameters, `lean-back`'s) or, if `None`, found in process from the
    /// gait's fixed point (the Newton search on the section, sampled at 5 ms as `biped
    /// limit-cycle --samples`). The fixed point `e_n` is measured against is then that of the
    /// zero-order-hold loop at `dt` that the runs walk (the continuous cycle's differs from it by
    /// up to 1e-2 for a gait designed on the FMUs' hold), else the file's.
    pub fn for_gait(
        gains: &str,
        gait: &controller::gaits::Gait,
        cycle: Option<&str>,
        dt: f64,
    ) -> Result<Setup, String> {
        let plant = gait.plant_params().map_err(|e| e.0)?;
        let ctrl = gait.controller_params().map_err(|e| e.0)?;
        controller::hinf::HinfGains::from_json(gains)
            .and_then(|g| g.check_made_with(&ctrl))
            .map_err(|e| format!("the gains for the gait {}: {e}", gait.name))?;
        let mut s = match cycle {
            Some(text) => {
                let cycle = LimitCycleSamples::from_json(text).map_err(|e| e.to_string())?;
                Setup::of(gains, plant, ctrl, cycle)?
            }
            None => {
                let cycle = crate::gait::cycle_samples_at(gait, gait.slope, &gait.fixed_point, CYCLE_SAMPLE_INTERVAL)?;
                let mut map = ZohMap { plant: plant.clone(), ctrl: ctrl.clone(), tol: crate::gait::MAP_TOL, dt };
                let lc = find_limit_cycle(&mut map, gait.fixed_point, &crate::gait::gait_newton())
                    .map_err(|e| format!("the gait's cycle with a hold of {dt} s: {e}"))?;
                let mut s = Setup::of(gains, plant, ctrl, cycle)?;
                s.x_star = lc.fixed_point;
                s
            }
        };
        s.hybrid = gait.hybrid_params().map_err(|e| e.0)?;
        s.dt = dt;
        Ok(s)
    }

    fn of(gains: &str, plant: Params, controller: ControllerParams, cycle: LimitCycleSamples) -> Result<Setup, String> {
        if (cycle.slope - plant.phi).abs() > 1e-12 {
            return Err(format!(
                "the limit-cycle samples are for slope {} rad, the plant's is {}",
                cycle.slope, plant.phi
            ));
        }
        let x_star = std::array::from_fn(|i| cycle.fixed_point[i]);
        Ok(Setup {
            x_star,
            plant,
            controller,
            hybrid: HybridParams::default(),
            gains: Arc::new(HinfSchedule::from_json(gains).map_err(|e| e.to_string())?),
            cycle: Arc::new(cycle),
            dt: crate::walking::DEFAULT_STEP,
            n_steps: 10,
            tol: crate::inprocess::WALK_TOL,
        })
    }

    /// The fixed point of the runs' loop: the start of the disturbance experiment, what `e_n`
    /// is measured against.
    pub fn fixed_point(&self) -> [f64; 12] {
        self.x_star
    }

    /// The hybrid law of these settings, in its initial supervisor state.
    pub fn hybrid_law(&self) -> Hybrid {
        let law = HybridController::new(self.controller.clone(), self.hybrid, self.gains.clone(), self.cycle.clone());
        Hybrid { law, state: SupervisorState::default() }
    }

    /// The law; PD alone measures eq. 27's distance only if `distance`.
    fn law(&self, hybrid: bool, distance: bool) -> Box<dyn ZohLaw> {
        if hybrid {
            Box::new(self.hybrid_law())
        } else {
            let cycle = distance.then(|| self.cycle.clone());
            Box::new(PdOnly { law: WalkingController::new(self.controller.clone()), cycle })
        }
    }

    /// One run from `x0` with disturbance `d`.
    pub fn run(
        &self,
        hybrid: bool,
        x0: &[f64; 12],
        d: &dyn Fn(f64) -> [f64; 6],
        record: bool,
    ) -> Result<(Outcome, LoopRun), String> {
        let mut law = self.law(hybrid, true);
        let run = self.walk_with(law.as_mut(), x0, d, f64::INFINITY, record)?;
        Ok((Outcome::of(&run, &self.fixed_point(), self.n_steps), run))
    }

    /// The loop of one run from `x0` with disturbance `d`: [`Setup::n_steps`] steps, up to
    /// `t_stop`, or a failure. PD alone does not measure eq. 27's distance here (the run's
    /// `left_basin_at` is `None`, its samples' `distance` NaN).
    pub fn walk(
        &self,
        hybrid: bool,
        x0: &[f64; 12],
        d: &dyn Fn(f64) -> [f64; 6],
        t_stop: f64,
        record: bool,
    ) -> Result<LoopRun, String> {
        let mut law = self.law(hybrid, false);
        self.walk_with(law.as_mut(), x0, d, t_stop, record)
    }

    fn walk_with(
        &self,
        law: &mut dyn ZohLaw,
        x0: &[f64; 12],
        d: &dyn Fn(f64) -> [f64; 6],
        t_stop: f64,
        record: bool,
    ) -> Result<LoopRun, String> {
        run_zoh(&self.plant, law, x0, self.n_steps, t_stop, self.dt, self.tol, d, record, self.hybrid.c)
    }
}

/// The result of one run.
#[derive(Clone, Debug, Serialize)]
pub struct Outcome {
    /// Walked all steps and ended on the cycle.
    pub converged: bool,
    /// First step from which the robot stays on the cycle (see the module docs).
    pub steps_to_converge: Option<usize>,
    /// Steps completed (ground collisions, or leg swaps out of double support after a swing; see
    /// [`LoopRun::records`]).
    pub steps: usize,
    /// Times of the leg swaps that were not steps (the start mode's lift-off from rest: no foot
    /// moved before it), s.
    pub swaps_without_step: Vec<f64>,
    /// The run ended in a failure (fall, scuff, ...).
    pub fallen: bool,
    pub failure: Option<String>,
    pub t_end: f64,
    /// `e_n` per step.
    pub step_errors: Vec<f64>,
    /// Step periods, s.
    pub step_times: Vec<f64>,
    /// Number of H-infinity phases and their total time, s.
    pub hinf_phases: usize,
    pub hinf_time: f64,
    /// Start times of the H-infinity phases, s.
    pub hinf_starts: Vec<f64>,
    /// First time eq. 27's distance exceeded `C`, s.
    pub left_basin_at: Option<f64>,
    /// Largest eq. 27 distance over the run (rad; needs a recorded run, else `None`).
    pub max_distance: Option<f64>,
    /// The start mode, if it acted (needs a recorded run).
    pub start: Option<StartSummary>,
}

/// What the start mode did ([`controller::start`]), from the communication points where it acted.
#[derive(Clone, Debug, Serialize)]
pub struct StartSummary {
    /// The last communication point of the start mode (the hand-over: the legs swap there), s.
    pub t_handover: f64,
    /// Communication points in the start mode.
    pub points: usize,
    /// Smallest normal force of a foot on the ground at those points but the last (the hand-over,
    /// whose torques pull the rear toe by `start_pull` so that it lifts there), N.
    pub min_normal: f64,
    /// Largest friction ratio `|F_t| / N` of a foot on the ground at the same points.
    pub max_friction_ratio: f64,
    /// The plant's contact sets in the order they were seen (codes, stance foot's bits low).
    pub contacts: Vec<u8>,
}

impl StartSummary {
    fn of(run: &LoopRun) -> Option<StartSummary> {
        let pts: Vec<_> = run.samples.iter().filter(|s| s.mode == controller::modes::START).collect();
        let last = pts.last()?;
        let mut min_normal = f64::INFINITY;
        let mut max_ratio = 0.0f64;
        let mut contacts: Vec<u8> = Vec::new();
        for (i, s) in pts.iter().enumerate() {
            if contacts.last() != Some(&s.contact) {
                contacts.push(s.contact);
            }
            if i + 1 == pts.len() {
                // the hand-over pulls the rear toe by design (it lifts there): not a force of the design
                break;
            }
            for (foot, shift) in [(0, 0), (1, 2)] {
                if (s.contact >> shift) & 3 != 0 {
                    let [t, n] = s.grf[foot];
                    min_normal = min_normal.min(n);
                    max_ratio = max_ratio.max(t.abs() / n);
                }
            }
        }
        Some(StartSummary {
            t_handover: last.t,
            points: pts.len(),
            min_normal,
            max_friction_ratio: max_ratio,
            contacts,
        })
    }
}

impl Outcome {
    fn of(run: &LoopRun, x_star: &[f64; 12], n_steps: usize) -> Outcome {
        let step_errors: Vec<f64> =
            run.records.iter().map(|r| (0..12).map(|i| (r.x[i] - x_star[i]).abs()).fold(0.0, f64::max)).collect();
        let steps = run.records.len();
        let fallen = run.failure.is_some();
        let on = |e: &f64| *e < ON_CYCLE_TOL;
        let steps_to_converge = if steps > 0 && step_errors.last().is_some_and(on) && !fallen {
            let first_off_from_end = step_errors.iter().rposition(|e| !on(e));
            Some(first_off_from_end.map_or(1, |i| i + 2))
        } else {
            None
        };
        Outcome {
            converged: !fallen && steps == n_steps && step_errors.last().is_some_and(on),
            steps_to_converge,
            steps,
            swaps_without_step: run.swaps_without_step.clone(),
            fallen,
            failure: run.failure.clone(),
            t_end: run.t_end,
            step_errors,
            step_times: run.records.iter().map(|r| r.period).collect(),
            hinf_phases: run.hinf_starts.len(),
            hinf_time: run.hinf_time,
            hinf_starts: run.hinf_starts.clone(),
            left_basin_at: run.left_basin_at,
            max_distance: (!run.samples.is_empty()).then(|| run.samples.iter().map(|s| s.distance).fold(0.0, f64::max)),
            start: StartSummary::of(run),
        }
    }
}

/// Both controllers on one experiment.
#[derive(Clone, Debug, Serialize)]
pub struct Comparison<T> {
    pub hybrid: T,
    pub pd_only: T,
}

/// The outcomes of section 4.2.
#[derive(Clone, Debug, Serialize)]
pub struct ZeroVelocity {
    /// The hybrid controller with its start mode, from [`zero_velocity_rear_stance`].
    pub hybrid: Outcome,
    /// PD + gravity compensation alone from [`ZERO_VELOCITY_X0`] (the paper's labels).
    pub pd_only: Outcome,
    /// PD + gravity compensation alone from [`zero_velocity_rear_stance`] (the start's labels).
    pub pd_only_rear_stance: Outcome,
}

/// Section 4.2 (see the module docs). Returns the outcomes and the runs (recorded) of the hybrid
/// controller and of PD alone from the paper's labels.
pub fn zero_velocity(s: &Setup) -> Result<(ZeroVelocity, Comparison<LoopRun>), String> {
    let none = |_t: f64| [0.0; 6];
    let rear = zero_velocity_rear_stance();
    let (h, hr) = s.run(true, &rear, &none, true)?;
    let (p, pr) = s.run(false, &ZERO_VELOCITY_X0, &none, true)?;
    let (pp, _) = s.run(false, &rear, &none, true)?;
    Ok((ZeroVelocity { hybrid: h, pd_only: p, pd_only_rear_stance: pp }, Comparison { hybrid: hr, pd_only: pr }))
}

/// Section 4.3 (both controllers) with the disturbance `d`.
pub fn disturbance(s: &Setup, d: &Eq28) -> Result<(Comparison<Outcome>, Comparison<LoopRun>), String> {
    let x0 = s.fixed_point();
    let f = |t: f64| d.at(t);
    let (h, hr) = s.run(true, &x0, &f, true)?;
    let (p, pr) = s.run(false, &x0, &f, true)?;
    Ok((Comparison { hybrid: h, pd_only: p }, Comparison { hybrid: hr, pd_only: pr }))
}

/// One perturbation of the basin study.
#[derive(Clone, Debug, Serialize)]
pub struct BasinPoint {
    /// Perturbation added to `x*` (12 entries).
    pub dx: Vec<f64>,
    pub hybrid: bool,
    pub pd_only: bool,
}

/// Result of [`basin`].
#[derive(Clone, Debug, Serialize)]
pub struct Basin {
    pub points: Vec<BasinPoint>,
    pub fraction_hybrid: f64,
    pub fraction_pd_only: f64,
}

/// The basin study: perturbations `dx = a * e` of the fixed point for each amplitude `a` in
/// `amplitudes` and each direction `e` in `directions` (12-vectors), walked without disturbance.
/// Perturbed states are projected back onto the plant's constraints by the plant itself (a state
/// the plant refuses counts as not converged for both).
pub fn basin(s: &Setup, amplitudes: &[f64], directions: &[[f64; 12]]) -> Result<Basin, String> {
    let x_star = s.fixed_point();
    let none = |_t: f64| [0.0; 6];
    let mut points = Vec::new();
    for &a in amplitudes {
        for e in directions {
            let x0: [f64; 12] = std::array::from_fn(|i| x_star[i] + a * e[i]);
            let ok = |hybrid| s.run(hybrid, &x0, &none, false).map(|(o, _)| o.converged).unwrap_or(false);
            points.push(BasinPoint { dx: (0..12).map(|i| a * e[i]).collect(), hybrid: ok(true), pd_only: ok(false) });
        }
    }
    let n = points.len().max(1) as f64;
    Ok(Basin {
        fraction_hybrid: points.iter().filter(|p| p.hybrid).count() as f64 / n,
        fraction_pd_only: points.iter().filter(|p| p.pd_only).count() as f64 / n,
        points,
    })
}

/// A recording of a run for [`crate::plot::write_plots`].
pub fn recording(run: &LoopRun) -> Recording {
    let mut names: Vec<String> =
        (1..=6).map(|i| format!("q[{i}]")).chain((1..=6).map(|i| format!("qd[{i}]"))).collect();
    names.extend(["step", "phase", "mode", "distance"].map(String::from));
    let mut rec = Recording::new(names);
    for s in &run.samples {
        rec.data.push(s.t);
        rec.data.extend_from_slice(&s.q);
        rec.data.extend_from_slice(&s.qd);
        rec.data.extend_from_slice(&[s.step as f64, s.phase as f64, s.mode as f64, s.distance]);
    }
    rec
}

/// Perturbation directions of the basin study: each of the velocities `qd2, qd3, qd4, qd6` and
/// the torso angle `q3`, both signs (the other entries are fixed by the section's constraints).
pub fn basin_directions() -> Vec<[f64; 12]> {
    let mut v = Vec::new();
    for i in [2, 7, 8, 9, 11] {
        for sgn in [1.0, -1.0] {
            let mut e = [0.0; 12];
            e[i] = sgn;
            v.push(e);
        }
    }
    v
}

/// Amplitudes of the basin study (rad, rad/s).
pub const BASIN_AMPLITUDES: [f64; 5] = [0.002, 0.005, 0.01, 0.02, 0.05];
