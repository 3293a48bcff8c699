//! Damped, forced oscillator `x'' = (F - k x - c x') / m`, integrated with
//! semi-implicit Euler in sub-steps of at most 1 ms. Exercises every
//! variable type, a tunable parameter, a discrete input, a terminal event
//! (`t_terminate`) and, on request, panics (`panic_on_step`) and model
//! errors (`fail_on_step`).

use fmi::model::{CoSimModel, Log, ModelError, ModelResult, StepOutcome, Value};
use fmi::serial::{Field, Reader, SerialError, Writer};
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

fmi::serial_record! {
    /// The oscillator model; its serialised state (`STATE_VERSION` 3) is these fields in this order.
    #[derive(Debug, Clone, PartialEq)]
    pub struct Oscillator {
        x: f64,
        v: f64,
        k: f64,
        c: f64,
        m: f64,
        x0: f64,
        f: f64,
        t_terminate: f64,
        time: f64,
        mode: i32,
        steps: i32,
        label: String,
        panic_on_step: bool,
        fail_on_step: bool,
    }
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
            Variable::real_output("x", Some("m"), "Position").with_vr(VR::X),
            Variable::real_output("v", Some("m/s"), "Velocity, der(x)").with_vr(VR::V),
            Variable::real_parameter("k", 1.0, Some("N/m"), "Spring stiffness").with_min(0.0).with_vr(VR::K),
            Variable::real_parameter("c", 0.1, Some("N.s/m"), "Damping <coefficient> & \"friction\"")
                .with_min(0.0)
                .tunable()
                .with_vr(VR::C),
            Variable::real_parameter("m", 1.0, Some("kg"), "Mass").with_min(0.0).with_vr(VR::M),
            Variable::real_parameter("x0", 1.0, Some("m"), "Initial position").with_vr(VR::X0),
            Variable::real_input("F", 0.0, Some("N"), "External force").with_vr(VR::F),
            Variable::integer_input("mode", 0, "Force multiplier (discrete input)").with_vr(VR::MODE),
            Variable::integer_output("steps", "Completed communication steps").with_vr(VR::STEPS),
            Variable::boolean_output("moving", "True while |v| > 1e-6").with_vr(VR::MOVING),
            Variable::string_parameter("label", "osc", "A free text label").with_vr(VR::LABEL),
            Variable::real_parameter(
                "t_terminate",
                1e9,
                Some("s"),
                "The model ends the simulation at this time (terminal event)",
            )
            .with_vr(VR::T_TERMINATE),
            Variable::boolean_parameter("panic_on_step", false, "Test hook: fmi2DoStep panics")
                .with_vr(VR::PANIC_ON_STEP),
            Variable::boolean_parameter("fail_on_step", false, "Test hook: fmi2DoStep fails with fmi2Error")
                .with_vr(VR::FAIL_ON_STEP),
            Variable::real_output("E", Some("J"), "Kinetic plus spring energy").with_vr(VR::ENERGY),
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
            default_experiment: DefaultExperiment {
                start_time: 0.0,
                stop_time: 10.0,
                tolerance: 1e-6,
                step_size: 1e-3,
            },
            needs_resources: false,
        }
    }

    fn variables() -> &'static VariableTable {
        table()
    }

    const LOG_CATEGORIES: &'static [(&'static str, &'static str)] =
        &[("logPhysics", "Sub-step details of the integrator")];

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

    fn setup_experiment(
        &mut self,
        _tolerance: Option<f64>,
        start_time: f64,
        _stop_time: Option<f64>,
    ) -> ModelResult<()> {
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
            return Ok(StepOutcome::Terminated {
                time: stop_at,
                reason: format!("t_terminate = {} reached", self.t_terminate),
            });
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
        self.write(w);
    }

    fn deserialize(r: &mut Reader<'_>) -> Result<Self, SerialError> {
        Oscillator::read(r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn serialised_state_round_trips_with_every_field_changed() {
        let changed = Oscillator {
            x: 2.0,
            v: -1.0,
            k: 3.0,
            c: 0.5,
            m: 2.5,
            x0: -1.0,
            f: 4.0,
            t_terminate: 7.0,
            time: 1.5,
            mode: 2,
            steps: 9,
            label: "changed".into(),
            panic_on_step: true,
            fail_on_step: true,
        };
        assert_eq!(changed.same_fields(&Oscillator::default()), Vec::<&str>::new());
        let mut w = Writer::new();
        changed.serialize(&mut w);
        let bytes = w.into_bytes();
        let mut r = Reader::new(&bytes);
        assert_eq!(Oscillator::deserialize(&mut r).unwrap(), changed);
        r.finish().unwrap();
        for cut in 0..bytes.len() {
            assert!(Oscillator::deserialize(&mut Reader::new(&bytes[..cut])).is_err(), "accepted {cut} bytes");
        }
    }
}
