//! The walking controller as an FMI 2.0 co-simulation model (FMU `biped_controller`).
//!
//! [`slots`] is the single source of truth of the FMU's variables: a value reference is the
//! index into that table, and the same entries give `modelDescription.xml`, the documentation
//! page and the dispatch of the getters and setters below. The control law is the `controller`
//! crate's; this file only maps variables onto it.
//!
//! Three laws, chosen by the parameter `law`:
//! * `law = 1` (default): PD (eq 15) + gravity compensation (eq 16-18), a static law;
//! * `law = 2`: the hybrid controller of section 3.2 ([`controller::hybrid`]): the supervisor of
//!   eq 27 switches to the nonlinear H-infinity tracking controller when the robot is farther
//!   than `C` from the limit cycle. It needs the FMU's resources: `hinf_gains.json` (from
//!   `biped synth`) and `limit_cycle.json` (from `biped limit-cycle --samples`), read from
//!   `fmuResourceLocation` at instantiation;
//! * `law = 3`: the hold law ([`controller::hold`], for standing): a PD with `Kp_hold`, `Kd_hold` on
//!   every actuated joint toward the pose latched at the first `fmi2DoStep` (the inputs at the start
//!   time), plus that pose's static torques (`tau_ff`) as feedforward. Before the first step the
//!   outputs show the law as if latched at the current inputs (the same torques at the start). The
//!   latched pose is part of the FMU state and is forgotten by `fmi2Reset`.
//!
//! All have direct feedthrough: outputs are computed from the *current* inputs (and, for the
//! hybrid law, the current communication point and the supervisor's state) whenever they are
//! read, so a master can set `q`, `qd`, `phase`, `step`, read `tau` and then step the plant
//! (Gauss-Seidel). `fmi2DoStep(t, h)` commits the supervisor's decision for the inputs at `t`
//! (the same decision the outputs showed) and advances the time to `t + h`.

use controller::cycle::{LimitCycleSamples, CYCLE_FILE};
use controller::hinf::{HinfGains, HinfSchedule, GAINS_DIR, GAINS_FILE};
use controller::hold::{HoldGains, HoldPose};
use controller::hybrid::{HybridController, HybridOutput, HybridParams, Mode, ReferenceKind, SupervisorState};
use controller::params::ControllerParams;
use controller::pd;
use controller::{modes, TorqueParts, WalkingController};
use fmi::model::{CoSimModel, Log, ModelError, ModelResult, StepOutcome, Value};
use fmi::serial::{Field, Reader, SerialError, Writer};
use fmi::vars::{si_units, DefaultExperiment, ModelInfo, UnitDef, VariableTable};
use plant::impact::wrap_pi;
use std::cell::OnceCell;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};

mod vars;
use vars::{check_integer, slot, table, GAIN_D_UNIT};
pub use vars::{slots, Slot};

/// `law` values.
pub const LAW_PD: i32 = 1;
/// See [`LAW_PD`].
pub const LAW_HYBRID: i32 = 2;
/// See [`LAW_PD`].
pub const LAW_HOLD: i32 = 3;

/// The resources of the hybrid law, loaded once per folder and process (instances and
/// deserialised FMU states share them).
#[derive(Debug)]
pub struct Resources {
    /// The gains, each with its file (relative to `resources/`): `gains/*.json` in name order
    /// (the per-gait designs, each recording the parameters it was made with), then
    /// [`GAINS_FILE`] (the paper's design, which records none). The hybrid law takes the first
    /// made with its parameters.
    pub gains: Vec<(String, Arc<HinfSchedule>, HinfGains)>,
    /// The limit cycles, each with its file (relative to `resources/`): [`CYCLE_FILE`], then
    /// `cycles/*.json` in name order. The hybrid law takes the first made with its parameters.
    pub cycles: Vec<(String, Arc<LimitCycleSamples>)>,
}

/// The folder of `resources/` with the named gaits' limit cycles besides [`CYCLE_FILE`].
pub const CYCLES_DIR: &str = "cycles";

impl Resources {
    /// The first gains made with the parameters `c` ([`HinfGains::check_made_with`]).
    pub fn gains_for(&self, c: &ControllerParams) -> Result<(&str, Arc<HinfSchedule>), String> {
        first_made_with(self.gains.iter().map(|(f, s, g)| (f.as_str(), s, g.check_made_with(c))))
            .map_err(|why| format!("no gains in the resources were made with these controller parameters ({why})"))
    }

    /// The first cycle made with the parameters `c` (`Err`: why each one is not).
    pub fn cycle_for(&self, c: &ControllerParams) -> Result<(&str, Arc<LimitCycleSamples>), String> {
        first_made_with(self.cycles.iter().map(|(f, cycle)| (f.as_str(), cycle, cycle.check_made_with(c)))).map_err(
            |why| {
                format!(
                    "no limit cycle in the resources was made with these controller parameters ({why}); make one with `biped limit-cycle --samples` and add it to resources/{CYCLES_DIR}/"
                )
            },
        )
    }
}

/// The first resource (file, item, its check against the controller's parameters) whose check
/// passed, or why each one failed (`file: reason; ...`).
fn first_made_with<'a, T: 'a>(
    items: impl Iterator<Item = (&'a str, &'a Arc<T>, Result<(), controller::ResourceError>)>,
) -> Result<(&'a str, Arc<T>), String> {
    let mut why = Vec::new();
    for (file, item, check) in items {
        match check {
            Ok(()) => return Ok((file, item.clone())),
            Err(e) => why.push(format!("{file}: {}", e.0)),
        }
    }
    Err(why.join("; "))
}

fn load_resources(dir: &Path) -> Result<Arc<Resources>, String> {
    static CACHE: OnceLock<Mutex<HashMap<PathBuf, Arc<Resources>>>> = OnceLock::new();
    let cache = CACHE.get_or_init(Default::default);
    if let Some(r) = cache.lock().map_err(|_| "resource cache poisoned".to_string())?.get(dir) {
        return Ok(r.clone());
    }
    let read = |f: &str| std::fs::read_to_string(dir.join(f)).map_err(|e| format!("{}: {e}", dir.join(f).display()));
    let json_files = |sub: &str| -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir.join(sub))
            .map(|entries| {
                entries
                    .filter_map(|e| e.ok())
                    .filter_map(|e| e.file_name().into_string().ok())
                    .filter(|n| n.ends_with(".json"))
                    .map(|n| format!("{sub}/{n}"))
                    .collect()
            })
            .unwrap_or_default();
        v.sort();
        v
    };
    let mut gain_files = json_files(GAINS_DIR);
    gain_files.push(GAINS_FILE.to_string());
    let gains = gain_files
        .into_iter()
        .map(|f| {
            let at = |e: controller::ResourceError| format!("{}: {e}", dir.join(&f).display());
            let g = HinfGains::from_json(&read(&f)?).map_err(at)?;
            let schedule = HinfSchedule::from_gains(g.clone()).map_err(at)?;
            Ok((f, Arc::new(schedule), g))
        })
        .collect::<Result<Vec<_>, String>>()?;
    let mut files = vec![CYCLE_FILE.to_string()];
    files.extend(json_files(CYCLES_DIR));
    let cycles = files
        .into_iter()
        .map(|f| {
            let c = LimitCycleSamples::from_json(&read(&f)?).map_err(|e| format!("{}: {e}", dir.join(&f).display()))?;
            Ok((f, Arc::new(c)))
        })
        .collect::<Result<Vec<_>, String>>()?;
    let r = Arc::new(Resources { gains, cycles });
    cache.lock().map_err(|_| "resource cache poisoned".to_string())?.insert(dir.to_path_buf(), r.clone());
    Ok(r)
}

/// The controller FMU model.
#[derive(Clone, Debug)]
pub struct ControllerFmu {
    controller: WalkingController,
    q: [f64; 6],
    qd: [f64; 6],
    phase: i32,
    step: i32,
    /// The torques for the current inputs and parameters, computed on the first get after a set.
    parts: OnceCell<TorqueParts>,
    law: i32,
    settings: HybridParams,
    /// The `resources/` folder given at instantiation.
    resource_dir: Option<PathBuf>,
    /// Its contents, or why they could not be read.
    resources: Result<Arc<Resources>, String>,
    /// The hybrid controller (law 2), built at the end of the initialisation.
    hybrid: Option<HybridController>,
    /// Its gains' file in the resources (for the log).
    gains_file: String,
    supervisor: SupervisorState,
    /// The current communication point.
    t: f64,
    /// The hybrid law's output for the current inputs and time.
    hybrid_output: OnceCell<HybridOutput>,
    /// The hold law's gains (law 3).
    hold_gains: HoldGains,
    /// The pose the hold law latched at its first `fmi2DoStep`, with its feedforward.
    hold: Option<HoldPose>,
    /// Before the latch: the hold law as if latched at the current inputs.
    hold_preview: OnceCell<HoldPose>,
    /// The hold law's torques for the current inputs.
    hold_tau: OnceCell<[f64; 6]>,
}

impl Default for ControllerFmu {
    fn default() -> Self {
        ControllerFmu {
            controller: WalkingController::default(),
            q: [0.0; 6],
            qd: [0.0; 6],
            phase: 1,
            step: 0,
            parts: OnceCell::new(),
            law: LAW_PD,
            settings: HybridParams::default(),
            resource_dir: None,
            resources: Err("no resource location was given".into()),
            hybrid: None,
            gains_file: String::new(),
            supervisor: SupervisorState::default(),
            t: 0.0,
            hybrid_output: OnceCell::new(),
            hold_gains: HoldGains::default(),
            hold: None,
            hold_preview: OnceCell::new(),
            hold_tau: OnceCell::new(),
        }
    }
}

impl ControllerFmu {
    /// The controller's parameters (for tests and in-process masters).
    pub fn params(&self) -> &ControllerParams {
        &self.controller.params
    }

    fn with_resources(dir: Option<&Path>) -> Self {
        let resources = match dir {
            Some(d) => load_resources(d),
            None => Err("no resource location was given".into()),
        };
        ControllerFmu { resource_dir: dir.map(Path::to_path_buf), resources, ..ControllerFmu::default() }
    }

    fn parts(&self) -> &TorqueParts {
        self.parts.get_or_init(|| self.controller.torque_parts(&self.q, &self.qd, self.phase))
    }

    fn hybrid_out(&self) -> Option<&HybridOutput> {
        let h = self.hybrid.as_ref()?;
        Some(
            self.hybrid_output
                .get_or_init(|| h.update(&self.supervisor, self.t, &self.q, &self.qd, self.phase, self.step).1),
        )
    }

    /// The hold law's pose and feedforward (law 3 only): the latched one, or before the latch the
    /// current inputs'.
    fn hold_pose(&self) -> Option<&HoldPose> {
        if self.law != LAW_HOLD {
            return None;
        }
        Some(match &self.hold {
            Some(h) => h,
            None => self.hold_preview.get_or_init(|| HoldPose::latch(&self.controller.params, &self.q)),
        })
    }

    fn hold_torques(&self) -> Option<&[f64; 6]> {
        let h = self.hold_pose()?;
        Some(self.hold_tau.get_or_init(|| h.torques(&self.hold_gains, &self.q, &self.qd)))
    }

    fn tau(&self, i: usize) -> f64 {
        if let Some(t) = self.hold_torques() {
            return t[i];
        }
        match self.hybrid_out() {
            Some(o) => o.tau[i],
            None => self.parts().total[i],
        }
    }

    /// The value of a Real variable: one dispatch on its slot.
    #[inline]
    fn real(&self, s: Slot) -> f64 {
        let p = &self.controller.params;
        match s {
            Slot::Q(i) => self.q[i],
            Slot::Qd(i) => self.qd[i],
            Slot::Tau(i) => self.tau(i),
            Slot::Distance => self.hybrid_out().map_or(0.0, |o| o.distance),
            Slot::BasinC => self.settings.c,
            Slot::BasinCOut => self.settings.c_out,
            Slot::TauGc(i) if self.law != LAW_HOLD => self.parts().gc[i],
            Slot::TauFf(i) => self.hold_pose().map_or(0.0, |h| h.feedforward[i]),
            Slot::KpHold => self.hold_gains.kp,
            Slot::KdHold => self.hold_gains.kd,
            Slot::K0 => p.model.k0,
            Slot::KM => p.model.km,
            Slot::ThetaTorso => wrap_pi(pd::torso_angle(&self.q)),
            Slot::ThetaSwingFoot => wrap_pi(pd::swing_foot_angle(&self.q)),
            Slot::ETorso => pd::torso_error(p, &self.q),
            Slot::Kp4 => p.kp4,
            Slot::Kd4 => p.kd4,
            Slot::Kp6 => p.kp6,
            Slot::Kd6 => p.kd6,
            Slot::Theta4d => p.torso_setpoint,
            Slot::Theta6d => p.theta6_setpoint,
            Slot::Phi => p.phi,
            Slot::Phi0 => p.phi0,
            Slot::GcToe => p.gc_toe,
            Slot::Mass(i) => p.model.m[i],
            Slot::Length(i) => p.model.l[i],
            Slot::Com(i) => p.model.c[i],
            Slot::Inertia(i) => p.model.inertia[i],
            Slot::G0 => p.model.g0,
            Slot::Swing(i) => p.swing.values()[i],
            Slot::SlopeSchedule(i) => p.slope_schedule.values()[i],
            Slot::Start(i) => self.settings.start.values()[i],
            Slot::Allocation(i) => self.settings.allocation.values()[i],
            _ => 0.0,
        }
    }

    fn invalidate(&mut self) {
        fmi::model::clear_cache(&mut self.parts);
        fmi::model::clear_cache(&mut self.hybrid_output);
        fmi::model::clear_cache(&mut self.hold_preview);
        fmi::model::clear_cache(&mut self.hold_tau);
    }

    fn build_hybrid(&mut self) -> ModelResult<()> {
        self.hybrid = None;
        if self.law == LAW_HYBRID {
            let r = self
                .resources
                .as_ref()
                .map_err(|e| ModelError::error(format!("law = 2 (hybrid) needs the FMU's resources: {e}")))?;
            let (file, cycle) = r
                .cycle_for(&self.controller.params)
                .map_err(|e| ModelError::error(format!("law = 2 (hybrid): {e}")))?;
            let (gains_file, gains) = r
                .gains_for(&self.controller.params)
                .map_err(|e| ModelError::error(format!("law = 2 (hybrid): {e}")))?;
            self.gains_file = gains_file.to_string();
            self.settings
                .start
                .validate(self.controller.params.model.l[5])
                .map_err(|e| ModelError::error(format!("law = 2 (hybrid): {}: {}", e.name, e.message)))?;
            self.settings
                .allocation
                .validate(&self.controller.params.model)
                .map_err(|e| ModelError::error(format!("law = 2 (hybrid): {}: {}", e.name, e.message)))?;
            if self.settings.reference == ReferenceKind::Phase && !cycle.phase_monotone() {
                return Err(ModelError::error(format!("reference = 3 (phase-indexed) needs a limit cycle whose stance-leg angle q1+q2 is monotone before the knee strike; {file}'s is not")));
            }
            self.hybrid = Some(HybridController::new(self.controller.params.clone(), self.settings, gains, cycle));
        }
        Ok(())
    }
}

impl CoSimModel for ControllerFmu {
    fn info() -> ModelInfo {
        let mut units = si_units();
        units.push(UnitDef::new(GAIN_D_UNIT, 1, 2, -1, -1));
        // the start law's torso gains (computed torque: an acceleration per error)
        units.push(UnitDef::new("1/s2", 0, 0, -2, 0));
        units.push(UnitDef::new("1/s", 0, 0, -1, 0));
        ModelInfo {
            model_name: "biped_controller",
            model_identifier: "biped_controller",
            guid: "{9c3f6d2e-41a8-4e57-b0c2-c0a7b011e001}",
            description: "Walking controller of the biped (Siqueira, Terra, Tubota, section 3): PD loops on the absolute torso \
                          angle (tau3) and the swing-foot angle (tau6), eq 15, plus the gravity compensation of eq 16-18 \
                          (law 1); the hybrid H-infinity controller of section 3.2 (law 2); a hold law for standing (law 3). \
                          Direct feedthrough: inputs q, qd, phase from the plant; outputs the joint torques.",
            version: env!("CARGO_PKG_VERSION"),
            author: "biped co-simulation kit contributors",
            units,
            default_experiment: DefaultExperiment { start_time: 0.0, stop_time: 1.0, tolerance: 1e-9, step_size: 1e-3 },
            needs_resources: false,
        }
    }

    fn variables() -> &'static VariableTable {
        table()
    }

    fn instantiate(resources: Option<&Path>) -> ModelResult<Self> {
        // Unreadable resources are reported when law = 2 asks for them.
        Ok(ControllerFmu::with_resources(resources))
    }

    fn get_real(&self, vr: u32) -> f64 {
        self.real(slot(vr))
    }

    fn get_reals(&self, vrs: &[u32], out: &mut [f64]) {
        let slots = slots();
        fmi::model::fill(vrs, out, |vr| self.real(slots[vr as usize].0));
    }

    /// The discrete inputs and parameters have ranges (inlined: a no-op for the Reals).
    #[inline]
    fn check_value(&self, vr: u32, value: Value<'_>) -> ModelResult<()> {
        match value {
            Value::Integer(x) => check_integer(slot(vr), x),
            _ => Ok(()),
        }
    }

    fn set_real(&mut self, vr: u32, value: f64) {
        self.set_reals(&[vr], &[value]);
    }

    /// The outputs follow the inputs: their caches are cleared once per call.
    fn set_reals(&mut self, vrs: &[u32], values: &[f64]) {
        self.invalidate();
        let (slots, p) = (slots(), &mut self.controller.params);
        for (&vr, &value) in vrs.iter().zip(values) {
            match slots[vr as usize].0 {
                Slot::Q(i) => self.q[i] = value,
                Slot::Qd(i) => self.qd[i] = value,
                Slot::Kp4 => p.kp4 = value,
                Slot::Kd4 => p.kd4 = value,
                Slot::Kp6 => p.kp6 = value,
                Slot::Kd6 => p.kd6 = value,
                Slot::Theta4d => p.torso_setpoint = value,
                Slot::Theta6d => p.theta6_setpoint = value,
                Slot::Phi => {
                    p.phi = value;
                    p.model.phi = value;
                }
                Slot::Phi0 => p.phi0 = value,
                Slot::GcToe => p.gc_toe = value,
                Slot::Mass(i) => p.model.m[i] = value,
                Slot::Length(i) => p.model.l[i] = value,
                Slot::Com(i) => p.model.c[i] = value,
                Slot::Inertia(i) => p.model.inertia[i] = value,
                Slot::G0 => p.model.g0 = value,
                Slot::BasinC => self.settings.c = value,
                Slot::BasinCOut => self.settings.c_out = value,
                Slot::KpHold => self.hold_gains.kp = value,
                Slot::KdHold => self.hold_gains.kd = value,
                Slot::K0 => p.model.k0 = value,
                Slot::KM => p.model.km = value,
                Slot::Swing(i) => *p.swing.value_mut(i) = value,
                Slot::SlopeSchedule(i) => *p.slope_schedule.value_mut(i) = value,
                Slot::Start(i) => *self.settings.start.value_mut(i) = value,
                Slot::Allocation(i) => *self.settings.allocation.value_mut(i) = value,
                // outputs: the instance lets no write through to them
                _ => {}
            }
        }
    }

    fn get_integer(&self, vr: u32) -> i32 {
        match slot(vr) {
            Slot::Phase => self.phase,
            Slot::Step => self.step,
            Slot::Mode if self.law == LAW_HOLD => modes::HOLD,
            Slot::Mode => self.hybrid_out().map_or(self.controller.mode(), |o| o.mode),
            Slot::HoldSupport => self.hold_pose().map_or(0, |h| h.support.code()),
            Slot::Law => self.law,
            Slot::Reference => self.settings.reference.code(),
            Slot::HinfPhases => self.supervisor.switches as i32,
            Slot::Qp => self.settings.allocation.apply.code(),
            Slot::StartSettle => self.settings.settle_steps,
            Slot::AllocationStatus => self.hybrid_out().and_then(|o| o.allocation).map_or(0, |a| a.code()),
            _ => 0,
        }
    }

    /// A value [`CoSimModel::check_value`] accepted.
    fn set_integer(&mut self, vr: u32, value: i32) {
        self.invalidate();
        match slot(vr) {
            Slot::Law => self.law = value,
            Slot::Reference => {
                self.settings.reference = ReferenceKind::from_code(value).unwrap_or(self.settings.reference)
            }
            Slot::Phase => self.phase = value,
            Slot::Step => self.step = value,
            Slot::StartSettle => self.settings.settle_steps = value,
            Slot::Qp => {
                self.settings.allocation.apply =
                    controller::allocation::AllocationScope::from_code(value).unwrap_or(self.settings.allocation.apply)
            }
            _ => {}
        }
    }

    fn get_boolean(&self, vr: u32) -> bool {
        match slot(vr) {
            Slot::GravityCompensation => self.controller.params.gravity_compensation,
            Slot::StartEnabled => self.settings.start.enabled,
            _ => false,
        }
    }

    fn set_boolean(&mut self, vr: u32, value: bool) {
        self.invalidate();
        match slot(vr) {
            Slot::GravityCompensation => self.controller.params.gravity_compensation = value,
            Slot::StartEnabled => self.settings.start.enabled = value,
            _ => {}
        }
    }

    fn exit_initialization(&mut self, log: &mut dyn Log) -> ModelResult<()> {
        let p = &self.controller.params;
        p.validate().map_err(|e| ModelError::error(e.to_string()))?;
        log.log(
            "logEvents",
            &format!(
                "PD Kp4 = {}, Kd4 = {}, Kp6 = {}, Kd6 = {}, theta4d = {} rad, theta6d = {} rad; gravity compensation {} (phi = {} rad, phi0 = {} rad, beta = {} rad)",
                p.kp4,
                p.kd4,
                p.kp6,
                p.kd6,
                p.torso_setpoint,
                p.theta6_setpoint,
                if p.gravity_compensation { "on" } else { "off" },
                p.phi,
                p.phi0,
                p.beta()
            ),
        );
        self.hold_gains.validate().map_err(|e| ModelError::error(e.to_string()))?;
        if !(self.settings.c.is_finite() && self.settings.c > 0.0) {
            return Err(ModelError::error(format!("C must be > 0, got {}", self.settings.c)));
        }
        self.build_hybrid()?;
        if self.law == LAW_HYBRID {
            log.log(
                "logEvents",
                &format!(
                    "hybrid law: C = {} rad, C_out = {} rad, reference {:?}, torque allocation {:?}, gains resources/{}",
                    self.settings.c, self.settings.c_out, self.settings.reference, self.settings.allocation.apply, self.gains_file
                ),
            );
        }
        if self.law == LAW_HOLD {
            log.log(
                "logEvents",
                &format!(
                    "hold law: Kp_hold = {} N.m/rad, Kd_hold = {} N.m.s/rad; the pose is latched at the first step",
                    self.hold_gains.kp, self.hold_gains.kd
                ),
            );
        }
        self.supervisor = SupervisorState::default();
        self.hold = None;
        self.invalidate();
        Ok(())
    }

    fn setup_experiment(
        &mut self,
        _tolerance: Option<f64>,
        start_time: f64,
        _stop_time: Option<f64>,
    ) -> ModelResult<()> {
        self.t = start_time;
        self.invalidate();
        Ok(())
    }

    fn do_step(&mut self, t: f64, h: f64, log: &mut dyn Log) -> ModelResult<StepOutcome> {
        if let Some(hc) = &self.hybrid {
            let (next, out) = hc.update(&self.supervisor, t, &self.q, &self.qd, self.phase, self.step);
            if next.switches > self.supervisor.switches {
                log.log(
                    "logEvents",
                    &format!("t = {t} s: distance {:.4} rad > C: H-infinity until the knee strike", out.distance),
                );
            }
            self.supervisor = next;
        }
        if self.law == LAW_HOLD && self.hold.is_none() {
            let h = HoldPose::latch(&self.controller.params, &self.q);
            log.log(
                "logEvents",
                &format!(
                    "t = {t} s: hold law latched q = {:?} rad, feedforward {:?} N.m ({:?})",
                    h.pose, h.feedforward, h.support
                ),
            );
            self.hold = Some(h);
        }
        self.t = t + h;
        self.invalidate();
        Ok(StepOutcome::Completed)
    }

    fn reset(&mut self) -> ModelResult<()> {
        // Back to the start values; the resources stay (they came with the instantiation).
        *self = ControllerFmu {
            resource_dir: self.resource_dir.take(),
            resources: self.resources.clone(),
            ..ControllerFmu::default()
        };
        Ok(())
    }

    const STATE_VERSION: u32 = 7;

    fn serialize(&self, w: &mut Writer) {
        ControllerRecord::of(self).write(w);
    }

    fn deserialize(r: &mut Reader<'_>) -> Result<Self, SerialError> {
        ControllerRecord::read(r)?.into_model()
    }
}

mod state;
use state::ControllerRecord;

#[cfg(test)]
mod tests;
