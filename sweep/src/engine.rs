//! One run interface for the in-process loops and the FMUs: an [`Engine`] checks the spec's names, gives their nominal values and makes [`Runner`]s that walk one run each.
//!
//! * **In process** ([`Engine::InProcess`]): the zero-order-hold loop of `analysis`
//!   ([`analysis::experiment::Setup::walk`]) with PD + gravity compensation or the hybrid
//!   controller, at the spec's communication step. Names are the FMUs' variable names, applied by
//!   `controller::gaits` (`set_plant`, `set_controller`, `set_supervisor`): the plant's parameters
//!   change the plant only, the controller's model copy keeps the gait's values unless the spec
//!   varies `controller.m[i]` and the like.
//! * **FMUs** ([`Engine::Fmu`]): any plant and controller FMU through [`cosim::CoSim`], loaded
//!   once per runner and re-initialised per run with that run's start values
//!   ([`CoSim::set_run_start`]). A third-party controller (only `q`, `qd` in and `tau` out) gets
//!   none of the gait's controller values.
//!
//! The disturbance of eq. 28 (`disturbance.scale`, `.t_f`, `.sigma`) acts on both: in process
//! as a function of time inside the plant's integration, through FMUs on the plant's inputs
//! `d[1]`..`d[6]`, set by the master at each communication point to eq. 28's value at the middle
//! of the step and held over it (the same impulse per step to second order in the step).
//!
//! Both start from the gait's fixed point (the in-process loop's at the spec's step, the gait
//! file's for FMUs) with `q0[i]`, `qd0[i]` replaced where the spec sets them.

use std::path::PathBuf;

use analysis::experiment::{builtin_cycle_for, builtin_gains_for, Eq28, Setup};
use analysis::fmu_steps::{PlantStep, StepWatch};
use analysis::hybrid_loop::AllocationPeaks;
use analysis::inprocess::MAX_STEP_TIME;
use analysis::walking::{biped_options, gait_start};
use analysis::StepError;
use controller::gaits::{self, Gait};
use cosim::{CoSim, CoSimOptions, ExternalInputs, StepStatus, UnpackLimits};
use fmi::import::{read_model_description, ModelDescription};
use fmi::vars::Causality;

use crate::spec::{EngineSpec, Spec, Target};

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Stop {
    /// It walked its steps, or reached `t_max`.
    Done,
    /// The robot failed: the plant's failure by name ([`plant::Failure::name`]), or
    /// `no-collision` when a step took longer than [`MAX_STEP_TIME`] (the robot stopped).
    Failed(String),
}

/// What one run did.
#[derive(Debug, Clone, PartialEq)]
pub struct RunResult {
    /// The start state `[q; qd]`.
    pub x0: [f64; 12],
    /// The state just after each ground collision.
    pub returns: Vec<[f64; 12]>,
    /// Simulated time at the end, s.
    pub t_end: f64,
    pub stop: Stop,
    /// The plant's peaks while the torque allocation acted (`None`: it never did).
    pub limits: Option<AllocationPeaks>,
}

/// Walks runs, one at a time (one per thread: it may hold loaded FMUs).
pub trait Runner {
    /// One run with these values (the varied quantities; the spec's `[set]` are in the engine).
    /// `Err` is a run that could not be done (a refused parameter, a failed FMI call).
    fn run(&mut self, values: &[(Target, f64)]) -> Result<RunResult, String>;
}

/// What runs a sweep's closed loops.
pub enum Engine {
    InProcess(InProcess),
    Fmu(FmuEngine),
}

/// The index into `[q; qd]` of `q0[i]` or `qd0[i]`.
pub fn state_index(name: &str) -> Option<usize> {
    let (base, rest) = name.split_once('[')?;
    let i: usize = rest.strip_suffix(']')?.parse().ok()?;
    if !(1..=6).contains(&i) {
        return None;
    }
    match base {
        "q0" => Some(i - 1),
        "qd0" => Some(i + 5),
        _ => None,
    }
}

fn disturbance_field<'a>(d: &'a mut Eq28, name: &str) -> &'a mut f64 {
    match name {
        "scale" => &mut d.scale,
        "t_f" => &mut d.t_f,
        "sigma" => &mut d.sigma,
        _ => unreachable!("checked by Target::parse"),
    }
}

/// Field `name` of eq. 28 as `d` has it (the printed disturbance's if `d` is off).
fn disturbance_value(d: Option<Eq28>, name: &str) -> f64 {
    *disturbance_field(&mut d.unwrap_or_default(), name)
}

/// Sets field `name` of eq. 28 in `d`, switching it on (from the printed values) if it was off.
fn set_disturbance(d: &mut Option<Eq28>, name: &str, v: f64) {
    *disturbance_field(d.get_or_insert_with(Eq28::default), name) = v;
}

impl Engine {
    /// The engine of `spec`, with the spec's `[set]` values applied (an unknown name or a refused
    /// value is an error naming its line). FMUs are not loaded here, only their descriptions read.
    pub fn new(spec: &Spec, unpack: UnpackLimits) -> Result<Engine, crate::spec::SpecError> {
        let err = |message: String| crate::spec::SpecError { line: None, message };
        let gait = gaits::builtin(&spec.gait).map_err(|e| err(format!("gait: {e}")))?;
        let mut e = match &spec.engine {
            EngineSpec::InProcess { hybrid, gains } => {
                Engine::InProcess(InProcess::new(spec, &gait, *hybrid, gains).map_err(err)?)
            }
            EngineSpec::Fmu { plant, controller } => {
                Engine::Fmu(FmuEngine::new(spec, &gait, plant, controller.as_ref(), unpack).map_err(err)?)
            }
        };
        for (t, v, line) in &spec.set {
            e.set_base(t, *v).map_err(|m| crate::spec::SpecError { line: Some(*line), message: m })?;
        }
        Ok(e)
    }

    /// The value of `t` every run starts from (the gait's, after `[set]`); an error if the
    /// engine has no such quantity.
    pub fn nominal(&self, t: &Target) -> Result<f64, String> {
        match self {
            Engine::InProcess(e) => e.nominal(t),
            Engine::Fmu(e) => e.nominal(t),
        }
    }

    /// The fixed point the runs start from and `classify.reference = "fixed-point"` compares with.
    pub fn fixed_point(&self) -> [f64; 12] {
        match self {
            Engine::InProcess(e) => e.x0,
            Engine::Fmu(e) => e.x0,
        }
    }

    fn set_base(&mut self, t: &Target, v: f64) -> Result<(), String> {
        match self {
            Engine::InProcess(e) => {
                let mut x0 = e.x0;
                apply(&mut e.setup, &mut x0, &mut e.disturbance, t, v)?;
                e.x0 = x0;
                Ok(())
            }
            Engine::Fmu(e) => e.set_base(t, v),
        }
    }

    /// A runner (for FMUs: loads them).
    pub fn runner(&self) -> Result<Box<dyn Runner + '_>, String> {
        match self {
            Engine::InProcess(e) => Ok(Box::new(InProcessRunner(e))),
            Engine::Fmu(e) => Ok(Box::new(FmuRunner { cosim: e.load()?, e, d_inputs: None })),
        }
    }
}

/// The project's laws in process.
pub struct InProcess {
    setup: Setup,
    hybrid: bool,
    t_max: f64,
    x0: [f64; 12],
    disturbance: Option<Eq28>,
}

impl InProcess {
    fn new(spec: &Spec, gait: &Gait, hybrid: bool, gains: &crate::spec::Gains) -> Result<InProcess, String> {
        use crate::spec::Gains;
        let cycle = builtin_cycle_for(gait)?;
        let gains = match gains {
            Gains::Gait => builtin_gains_for(gait).to_string(),
            Gains::Paper => analysis::experiment::BUILTIN_GAINS.to_string(),
            Gains::File(p) => std::fs::read_to_string(p).map_err(|e| format!("gains {}: {e}", p.display()))?,
        };
        let mut setup = Setup::for_gait(&gains, gait, cycle, spec.step)?;
        setup.n_steps = spec.steps;
        Ok(InProcess { x0: setup.fixed_point(), setup, hybrid, t_max: spec.t_max, disturbance: None })
    }

    fn nominal(&self, t: &Target) -> Result<f64, String> {
        let s = &self.setup;
        match t {
            Target::Plant(n) => match (state_index(n), n.as_str()) {
                (Some(i), _) => Ok(self.x0[i]),
                (None, "tol") => Ok(s.tol),
                _ => gaits::get_plant(&s.plant, n).map_err(|e| {
                    format!("plant.{n}: the in-process plant has no such parameter ({e}, q0[i], qd0[i], tol)")
                }),
            },
            Target::Controller(n) if gaits::supervisor_names().contains(&n.as_str()) => {
                gaits::get_supervisor(&s.hybrid, n)
            }
            Target::Controller(n) => gaits::get_controller(&s.controller, n)
                .map_err(|e| format!("controller.{n}: the in-process controller has no such parameter ({e}, C)")),
            Target::Disturbance(n) => Ok(disturbance_value(self.disturbance, n)),
        }
    }
}

/// Sets `t = v` on a run's setup, start state and disturbance.
fn apply(s: &mut Setup, x0: &mut [f64; 12], d: &mut Option<Eq28>, t: &Target, v: f64) -> Result<(), String> {
    match t {
        Target::Plant(n) => match (state_index(n), n.as_str()) {
            (Some(i), _) => x0[i] = v,
            (None, "tol") => s.tol = v,
            _ => gaits::set_plant(&mut s.plant, n, v).map_err(|e| format!("plant.{n}: {e}"))?,
        },
        Target::Controller(n) if gaits::supervisor_names().contains(&n.as_str()) => {
            gaits::set_supervisor(&mut s.hybrid, n, v).map_err(|e| format!("controller.{n}: {e}"))?
        }
        Target::Controller(n) => {
            gaits::set_controller(&mut s.controller, n, v).map_err(|e| format!("controller.{n}: {e}"))?
        }
        Target::Disturbance(n) => set_disturbance(d, n, v),
    }
    Ok(())
}

struct InProcessRunner<'a>(&'a InProcess);

impl Runner for InProcessRunner<'_> {
    fn run(&mut self, values: &[(Target, f64)]) -> Result<RunResult, String> {
        let e = self.0;
        let (mut s, mut x0, mut d) = (e.setup.clone(), e.x0, e.disturbance);
        for (t, v) in values {
            apply(&mut s, &mut x0, &mut d, t, *v)?;
        }
        s.plant.validate().map_err(|e| format!("plant: {e}"))?;
        s.controller.validate().map_err(|e| format!("controller: {e}"))?;
        s.hybrid.allocation.validate(&s.controller.model).map_err(|e| format!("controller: {e}"))?;
        let none = |_t: f64| [0.0; 6];
        let eq28 = d.map(|d| move |t: f64| d.at(t));
        let dist: &dyn Fn(f64) -> [f64; 6] = match &eq28 {
            Some(f) => f,
            None => &none,
        };
        let run = s.walk(e.hybrid, &x0, dist, e.t_max, false)?;
        let stop = match run.stop {
            None => Stop::Done,
            Some(StepError::Failed { failure, .. }) => Stop::Failed(failure.name().into()),
            Some(StepError::NoCollision { .. }) => Stop::Failed("no-collision".into()),
            Some(other) => return Err(other.to_string()),
        };
        Ok(RunResult {
            x0,
            returns: run.records.iter().map(|r| r.x).collect(),
            t_end: run.t_end,
            stop,
            limits: run.limits,
        })
    }
}

/// A plant FMU and a controller FMU (or none).
pub struct FmuEngine {
    plant: PathBuf,
    controller: Option<PathBuf>,
    plant_md: ModelDescription,
    controller_md: Option<ModelDescription>,
    opts: CoSimOptions,
    steps: usize,
    t_max: f64,
    x0: [f64; 12],
    /// Eq. 28 on the plant's inputs `d[i]` if the spec sets or varies it.
    disturbance: Option<Eq28>,
    /// Where the FMUs are unpacked once, by content ([`crate::fmu_cache`]); `None`: a
    /// temporary folder per runner.
    pub(crate) cache: Option<PathBuf>,
}

impl FmuEngine {
    fn new(
        spec: &Spec,
        gait: &Gait,
        plant: &PathBuf,
        controller: Option<&PathBuf>,
        unpack: UnpackLimits,
    ) -> Result<FmuEngine, String> {
        let md = |p: &PathBuf, role: &str| {
            read_model_description(p).map_err(|e| format!("the {role} FMU {}: {e}", p.display()))
        };
        let plant_md = md(plant, "plant")?;
        let controller_md = controller.map(|c| md(c, "controller")).transpose()?;
        let start = gait_start(gait, controller.map(|c| c.as_path()))?;
        let opts = CoSimOptions {
            step: spec.step,
            plant_start: start.plant,
            controller_start: start.controller,
            unpack,
            ..biped_options()
        };
        Ok(FmuEngine {
            plant: plant.clone(),
            controller: controller.cloned(),
            plant_md,
            controller_md,
            opts,
            steps: spec.steps,
            t_max: spec.t_max,
            x0: gait.fixed_point,
            disturbance: None,
            cache: None,
        })
    }

    /// The FMU that `t` names.
    fn side(&self, t: &Target) -> Result<FmuSide<'_>, String> {
        match t {
            Target::Plant(_) => {
                Ok(FmuSide { md: &self.plant_md, start: &self.opts.plant_start, role: "plant", path: &self.plant })
            }
            Target::Controller(_) => match (&self.controller_md, &self.controller) {
                (Some(md), Some(path)) => {
                    Ok(FmuSide { md, start: &self.opts.controller_start, role: "controller", path })
                }
                _ => Err(format!("{}: there is no controller FMU (set controller_fmu)", t.column())),
            },
            Target::Disturbance(_) => {
                Ok(FmuSide { md: &self.plant_md, start: &self.opts.plant_start, role: "plant", path: &self.plant })
            }
        }
    }

    /// The variable `t` names: it must exist and be settable (a parameter or an input). A
    /// disturbance quantity needs the plant's inputs `d[1]`..`d[6]`.
    fn check<'t>(&self, t: &'t Target) -> Result<&'t str, String> {
        let FmuSide { md, role, path, .. } = self.side(t)?;
        if let Target::Disturbance(n) = t {
            for name in D_INPUTS {
                if !md.variable(name).is_some_and(|v| v.causality == Causality::Input) {
                    return Err(format!(
                        "{}: eq. 28 acts on the plant's inputs d[1]..d[6], and the {role} FMU {} has no input {name}",
                        t.column(),
                        path.display()
                    ));
                }
            }
            return Ok(n);
        }
        let (Target::Plant(n) | Target::Controller(n) | Target::Disturbance(n)) = t;
        let v = md
            .variable(n)
            .ok_or_else(|| format!("{}: the {role} FMU {} has no variable {n:?}", t.column(), path.display()))?;
        if !matches!(v.causality, Causality::Parameter | Causality::Input) {
            return Err(format!(
                "{}: {n} of the {role} FMU is not a parameter or an input (causality {:?})",
                t.column(),
                v.causality
            ));
        }
        Ok(n)
    }

    fn nominal(&self, t: &Target) -> Result<f64, String> {
        let n = self.check(t)?;
        if let Target::Disturbance(_) = t {
            return Ok(disturbance_value(self.disturbance, n));
        }
        if let (Target::Plant(_), Some(i)) = (t, state_index(n)) {
            return Ok(self.x0[i]);
        }
        let FmuSide { md, start, role, .. } = self.side(t)?;
        if let Some((_, v)) = start.iter().rev().find(|(k, _)| k == n) {
            return Ok(*v);
        }
        let v = md.variable(n).expect("checked");
        v.start
            .as_deref()
            .and_then(|s| match s {
                "true" => Some(1.0),
                "false" => Some(0.0),
                _ => s.parse().ok(),
            })
            .ok_or_else(|| format!("{}: {n} of the {role} FMU has no numeric start value", t.column()))
    }

    fn set_base(&mut self, t: &Target, v: f64) -> Result<(), String> {
        let n = self.check(t)?.to_string();
        match (t, state_index(&n)) {
            (Target::Disturbance(_), _) => set_disturbance(&mut self.disturbance, &n, v),
            (Target::Plant(_), Some(i)) => self.x0[i] = v,
            (Target::Plant(_), None) => self.opts.plant_start.push((n, v)),
            _ => self.opts.controller_start.push((n, v)),
        }
        Ok(())
    }

    fn load(&self) -> Result<CoSim, String> {
        let Some(cache) = &self.cache else {
            return Ok(CoSim::new(&self.plant, self.controller.as_deref(), self.opts.clone())?);
        };
        let plant = crate::fmu_cache::unpacked(&self.plant, cache, &self.opts.unpack)?;
        let controller =
            self.controller.as_ref().map(|c| crate::fmu_cache::unpacked(c, cache, &self.opts.unpack)).transpose()?;
        Ok(CoSim::new(&plant, controller.as_deref(), self.opts.clone())?)
    }
}

/// One FMU of an [`FmuEngine`]: its description, start values, role and path.
struct FmuSide<'a> {
    md: &'a ModelDescription,
    start: &'a [(String, f64)],
    role: &'a str,
    path: &'a PathBuf,
}

struct FmuRunner<'a> {
    e: &'a FmuEngine,
    cosim: CoSim,
    /// The plant's `d[i]`, resolved at the first run with a disturbance.
    d_inputs: Option<ExternalInputs>,
}

/// The plant inputs eq. 28 drives.
const D_INPUTS: [&str; 6] = ["d[1]", "d[2]", "d[3]", "d[4]", "d[5]", "d[6]"];

impl Runner for FmuRunner<'_> {
    fn run(&mut self, values: &[(Target, f64)]) -> Result<RunResult, String> {
        let e = self.e;
        let (mut x0, mut plant, mut controller, mut d) = (e.x0, Vec::new(), Vec::new(), e.disturbance);
        for (t, v) in values {
            let n = e.check(t)?.to_string();
            match (t, state_index(&n)) {
                (Target::Disturbance(_), _) => set_disturbance(&mut d, &n, *v),
                (Target::Plant(_), Some(i)) => x0[i] = *v,
                (Target::Plant(_), None) => plant.push((n, *v)),
                _ => controller.push((n, *v)),
            }
        }
        let (c, d_inputs) = (&mut self.cosim, &mut self.d_inputs);
        c.set_run_start(&plant, &controller)?;
        c.initialize(Some(x0.as_slice()))?;
        if d.is_some() && d_inputs.is_none() {
            *d_inputs = Some(c.external_inputs(&D_INPUTS)?);
        }
        let h = e.opts.step;
        let mut returns = Vec::new();
        let mut t_last = 0.0;
        // the steps as the in-process loop counts them (a swap with no foot moved is none)
        let mut watch = StepWatch::new(c)?;
        // the limits while the torque allocation acts: a controller with the output `allocation`
        let allocation =
            c.controller_description().is_some_and(|md| md.variables.iter().any(|v| v.name == "allocation"));
        let mut limits: Option<AllocationPeaks> = None;
        let stop = loop {
            if returns.len() >= e.steps || c.time() >= e.t_max - 0.5 * e.opts.step {
                break Stop::Done;
            }
            if let (Some(d), Some(inputs)) = (&d, &*d_inputs) {
                c.set_external_inputs(inputs, &d.at(c.time() + 0.5 * h))?;
            }
            if let StepStatus::Terminated { .. } = c.step()? {
                let code = c.plant_integer("failure")?;
                break Stop::Failed(
                    plant::Failure::from_code(code).map_or(format!("terminated (failure {code})"), |f| f.name().into()),
                );
            }
            if allocation && c.controller_integer("allocation")? > 0 {
                let mut forces = plant::multicontact::ContactForces::default();
                let mut codes = [0u8; 2];
                for (f, code) in codes.iter_mut().enumerate() {
                    forces.foot[f] =
                        [c.plant_real(&format!("ft[{}]", f + 1))?, c.plant_real(&format!("fn[{}]", f + 1))?];
                    *code = c.plant_integer(&format!("contact[{}]", f + 1))? as u8;
                }
                let set = plant::multicontact::ContactSet::from_codes(codes[0], codes[1]);
                let ratio = controller::allocation::friction_ratio(set, &forces);
                let mut tau = [0.0; 6];
                for (i, t) in tau.iter_mut().enumerate() {
                    *t = c.controller_real(&format!("tau[{}]", i + 1))?;
                }
                limits = Some(limits.unwrap_or_default().with(ratio, &tau));
            }
            match watch.after_step(c)? {
                Some(PlantStep::Walked(t)) => {
                    let mut x = [0.0; 12];
                    for i in 0..6 {
                        x[i] = c.plant_real(&format!("qc[{}]", i + 1))?;
                        x[i + 6] = c.plant_real(&format!("qdc[{}]", i + 1))?;
                    }
                    returns.push(x);
                    t_last = t;
                }
                Some(PlantStep::SwapWithoutStep(t)) => t_last = t,
                None => {}
            }
            if c.time() - t_last > MAX_STEP_TIME {
                break Stop::Failed("no-collision".into());
            }
        };
        Ok(RunResult { x0, returns, t_end: c.time(), stop, limits })
    }
}
