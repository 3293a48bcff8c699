//! Damped, forced oscillator `x'' = (F - k x - c x') / m`, integrated with
//! semi-implicit Euler in sub-steps of at most 1 ms. Exercises every
//! variable type, a tunable parameter, a discrete input, a terminal event
//! (`t_terminate`) and, on request, panics (`panic_on_step`) and model
//! errors (`fail_on_step`).

use fmi::model::{CoSimModel, Log, ModelError, ModelResult, StepOutcome, Value};
use fmi::serial::{Reader, SerialError, Writer};
use fmi::vars::{si_units, DefaultExperiment, ModelInfo, Variable, VariableTable};
use std::path::Path;
use std::sync::OnceLock;

/// Value references of the oscillator.
#[allow(missing_docs, non_snake_case)]
pub mod VR {
    pub const X: u32 = 0;
    pub const V: u32 = 1;
    pub const K: u32 = 2;
    pub const C: u32 = 3;
    pub const M: u32 = 4;
    pub const X0: u32 = 5;
    pub const F: u32 = 6;
    pub const MODE: u32 = 7;
    pub const STEPS: u32 = 8;
    pub const MOVING: u32 = 9;
    pub const LABEL: u32 = 10;
    pub const T_TERMINATE: u32 = 11;
    pub const PANIC_ON_STEP: u32 = 12;
    pub const FAIL_ON_STEP: u32 = 13;
    pub const ENERGY: u32 = 14;
}

/// The oscillator model.
#[derive(Debug, Clone, PartialEq)]
pub struct Oscillator {
    x: f64,
    v: f64,
    k: f64,
    c: f64,
    m: f64,
    x0: f64,
    f: f64,
    mode: i32,
    steps: i32,
    label: String,
    t_terminate: f64,
    panic_on_step: bool,
    fail_on_step: bool,
    time: f64,
}

impl Default for Oscillator {
    fn default() -> Self {
        Oscillator {
            x: 1.0,
            v: 0.0,
            k: 1.0,
            c: 0.1,
            m: 1.0,
            x0: 1.0,
            f: 0.0,
            mode: 0,
            steps: 0,
            label: "osc".into(),
            t_terminate: 1e9,
            panic_on_step: false,
            fail_on_step: false,
            time: 0.0,
        }
    }
}

fn table() -> &'static VariableTable {
    static T: OnceLock<VariableTable> = OnceLock::new();
    T.get_or_init(|| {
        VariableTable::new(vec![
            Variable::real_output("x", VR::X, Some("m"), "Position"),
            Variable::real_output("v", VR::V, Some("m/s"), "Velocity, der(x)"),
            Variable::real_parameter("k", VR::K, 1.0, Some("N/m"), "Spring stiffness").with_min(0.0),
            Variable::real_parameter("c", VR::C, 0.1, Some("N.s/m"), "Damping <coefficient> & \"friction\"").with_min(0.0).tunable(),
            Variable::real_parameter("m", VR::M, 1.0, Some("kg"), "Mass").with_min(0.0),
            Variable::real_parameter("x0", VR::X0, 1.0, Some("m"), "Initial position"),
            Variable::real_input("F", VR::F, 0.0, Some("N"), "External force"),
            Variable::integer_input("mode", VR::MODE, 0, "Force multiplier (discrete input)"),
            Variable::integer_output("steps", VR::STEPS, "Completed communication steps"),
            Variable::boolean_output("moving", VR::MOVING, "True while |v| > 1e-6"),
            Variable::string_parameter("label", VR::LABEL, "osc", "A free text label"),
            Variable::real_parameter("t_terminate", VR::T_TERMINATE, 1e9, Some("s"), "The model ends the simulation at this time (terminal event)"),
            Variable::boolean_parameter("panic_on_step", VR::PANIC_ON_STEP, false, "Test hook: fmi2DoStep panics"),
            Variable::boolean_parameter("fail_on_step", VR::FAIL_ON_STEP, false, "Test hook: fmi2DoStep fails with fmi2Error"),
            Variable::real_output("E", VR::ENERGY, Some("J"), "Kinetic plus spring energy"),
        ])
    })
}

impl CoSimModel for Oscillator {
    fn info() -> ModelInfo {
        let mut units = si_units();
        units.push(fmi::vars::UnitDef::new("N/m", 1, 0, -2, 0));
        units.push(fmi::vars::UnitDef::new("N.s/m", 1, 0, -1, 0));
        ModelInfo {
            model_name: "fmi_testmodel",
            model_identifier: "fmi_testmodel",
            guid: "{0e5c1d3a-9b7f-4f61-8a2e-7e57ab1e0001}",
            description: "Damped forced oscillator for testing the fmi layer",
            version: "0.1.0",
            author: "biped co-simulation kit contributors",
            units,
            default_experiment: DefaultExperiment { start_time: 0.0, stop_time: 10.0, tolerance: 1e-6, step_size: 1e-3 },
            needs_resources: false,
        }
    }

    fn variables() -> &'static VariableTable {
        table()
    }

    const LOG_CATEGORIES: &'static [(&'static str, &'static str)] = &[("logPhysics", "Sub-step details of the integrator")];

    fn instantiate(_resources: Option<&Path>) -> ModelResult<Self> {
        Ok(Oscillator::default())
    }

    fn get_real(&self, vr: u32) -> f64 {
        match vr {
            VR::X => self.x,
            VR::V => self.v,
            VR::K => self.k,
            VR::C => self.c,
            VR::M => self.m,
            VR::X0 => self.x0,
            VR::F => self.f,
            VR::T_TERMINATE => self.t_terminate,
            VR::ENERGY => 0.5 * self.m * self.v * self.v + 0.5 * self.k * self.x * self.x,
            _ => 0.0,
        }
    }

    fn check_value(&self, vr: u32, value: Value<'_>) -> ModelResult<()> {
        match (vr, value) {
            (VR::M, Value::Real(m)) if m <= 0.0 => Err(ModelError::error(format!("m = {m} must be > 0"))),
            _ => Ok(()),
        }
    }

    fn set_real(&mut self, vr: u32, value: f64) {
        match vr {
            VR::K => self.k = value,
            VR::C => self.c = value,
            VR::M => self.m = value,
            VR::X0 => self.x0 = value,
            VR::F => self.f = value,
            VR::T_TERMINATE => self.t_terminate = value,
            _ => {}
        }
    }

    fn get_integer(&self, vr: u32) -> i32 {
        match vr {
            VR::MODE => self.mode,
            VR::STEPS => self.steps,
            _ => 0,
        }
    }

    fn set_integer(&mut self, vr: u32, value: i32) {
        if vr == VR::MODE {
            self.mode = value;
        }
    }

    fn get_boolean(&self, vr: u32) -> bool {
        match vr {
            VR::MOVING => self.v.abs() > 1e-6,
            VR::PANIC_ON_STEP => self.panic_on_step,
            VR::FAIL_ON_STEP => self.fail_on_step,
            _ => false,
        }
    }

    fn set_boolean(&mut self, vr: u32, value: bool) {
        match vr {
            VR::PANIC_ON_STEP => self.panic_on_step = value,
            VR::FAIL_ON_STEP => self.fail_on_step = value,
            _ => {}
        }
    }

    fn get_string(&self, vr: u32) -> &str {
        match vr {
            VR::LABEL => &self.label,
            _ => "",
        }
    }

    fn set_string(&mut self, vr: u32, value: &str) {
        if vr == VR::LABEL {
            self.label = value.to_string();
        }
    }

    fn setup_experiment(&mut self, _tolerance: Option<f64>, start_time: f64, _stop_time: Option<f64>) -> ModelResult<()> {
        self.time = start_time;
        Ok(())
    }

    fn exit_initialization(&mut self, log: &mut dyn Log) -> ModelResult<()> {
        if self.k < 0.0 {
            return Err(ModelError::error(format!("k = {} must be >= 0", self.k)));
        }
        self.x = self.x0;
        self.v = 0.0;
        log.log("logEvents", &format!("initialised at x = {}", self.x));
        Ok(())
    }

    fn do_step(&mut self, t: f64, h: f64, log: &mut dyn Log) -> ModelResult<StepOutcome> {
        if self.panic_on_step {
            panic!("panic_on_step is set");
        }
        if self.fail_on_step {
            return Err(ModelError::error("fail_on_step is set"));
        }
        let end = t + h;
        let stop_at = if self.t_terminate < end { self.t_terminate.max(t) } else { end };
        let n = ((stop_at - t) / 1e-3 - 1e-9).ceil().max(1.0) as usize;
        let dt = (stop_at - t) / n as f64;
        let force = self.f * (1 + self.mode) as f64;
        for _ in 0..n {
            let a = (force - self.k * self.x - self.c * self.v) / self.m;
            self.v += dt * a;
            self.x += dt * self.v;
        }
        log.log("logPhysics", &format!("{n} sub-steps of {dt} s"));
        self.time = stop_at;
        if stop_at < end {
            log.log("logEvents", &format!("terminal event at t = {stop_at}"));
            return Ok(StepOutcome::Terminated { time: stop_at, reason: format!("t_terminate = {} reached", self.t_terminate) });
        }
        self.steps += 1;
        Ok(StepOutcome::Completed)
    }

    fn reset(&mut self) -> ModelResult<()> {
        *self = Oscillator::default();
        Ok(())
    }

    const STATE_VERSION: u32 = 3;

    fn serialize(&self, w: &mut Writer) {
        for x in [self.x, self.v, self.k, self.c, self.m, self.x0, self.f, self.t_terminate, self.time] {
            w.f64(x);
        }
        w.i32(self.mode);
        w.i32(self.steps);
        w.str(&self.label);
        w.bool(self.panic_on_step);
        w.bool(self.fail_on_step);
    }

    fn deserialize(r: &mut Reader<'_>) -> Result<Self, SerialError> {
        let mut m = Oscillator::default();
        for x in [&mut m.x, &mut m.v, &mut m.k, &mut m.c, &mut m.m, &mut m.x0, &mut m.f, &mut m.t_terminate, &mut m.time] {
            *x = r.f64()?;
        }
        m.mode = r.i32()?;
        m.steps = r.i32()?;
        m.label = r.str()?;
        m.panic_on_step = r.bool()?;
        m.fail_on_step = r.bool()?;
        Ok(m)
    }
}
