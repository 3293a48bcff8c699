//! The Model Exchange side of the layer on a model of its own (a bouncing ball), through the
//! generic C-side functions (`fmi::export`, `fmi::export_me`) with raw pointers as a master passes
//! them: modelDescription.xml, the call sequence with a state jump at each bounce, the state
//! machine's refusals, and a panic inside the model caught as `fmi2Fatal` (the instance stays
//! freeable).

use fmi::abi::*;
use fmi::export as x;
use fmi::export_me as me;
use fmi::model::{CoSimModel, EventInfo, Log, ModelError, ModelExchange, ModelExchangeInfo, ModelResult, StepOutcome};
use fmi::serial::{Reader, SerialError, Writer};
use fmi::vars::{si_units, DefaultExperiment, ModelInfo, TableBuilder, Variable, VariableTable};
use std::path::Path;
use std::sync::OnceLock;

#[derive(Clone, Debug, PartialEq)]
struct Ball {
    h: f64,
    v: f64,
    e: f64,
    panic_in_derivatives: bool,
}

const G: f64 = 9.81;

fn table() -> &'static VariableTable {
    static T: OnceLock<VariableTable> = OnceLock::new();
    T.get_or_init(|| {
        let mut b = TableBuilder::new();
        b.push('h', Variable::real_output("h", Some("m"), "Height"));
        b.push('v', Variable::real_output("v", Some("m/s"), "Velocity, der(h)"));
        b.push('a', Variable::real_local("a", Some("m/s2"), "Acceleration, der(v)"));
        b.push('e', Variable::real_parameter("e", 0.7, Some("1"), "Restitution"));
        b.push('p', Variable::boolean_parameter("panic_in_derivatives", false, "Test hook"));
        b.declare_dependencies(|s| match s {
            'h' => Some((vec!['h'], vec![])),
            'v' => Some((vec!['v'], vec![])),
            'a' => Some((vec![], vec![])),
            _ => None,
        });
        b.declare_derivatives(|s| match s {
            'v' => Some('h'),
            'a' => Some('v'),
            _ => None,
        });
        VariableTable::new(b.into_entries().into_iter().map(|(_, v)| v).collect())
    })
}

impl CoSimModel for Ball {
    fn info() -> ModelInfo {
        ModelInfo {
            model_name: "ball",
            model_identifier: "ball",
            guid: "{00000000-0000-0000-0000-00000000ba11}",
            description: "A bouncing ball",
            version: "1",
            author: "tests",
            units: si_units(),
            default_experiment: DefaultExperiment { start_time: 0.0, stop_time: 1.0, tolerance: 1e-6, step_size: 1e-3 },
            needs_resources: false,
        }
    }
    fn variables() -> &'static VariableTable {
        table()
    }
    fn instantiate(_: Option<&Path>) -> ModelResult<Self> {
        Ok(Ball { h: 1.0, v: 0.0, e: 0.7, panic_in_derivatives: false })
    }
    fn get_real(&self, vr: u32) -> f64 {
        [self.h, self.v, -G, self.e][vr as usize]
    }
    fn set_real(&mut self, vr: u32, value: f64) {
        if vr == 3 {
            self.e = value;
        }
    }
    fn get_boolean(&self, _vr: u32) -> bool {
        self.panic_in_derivatives
    }
    fn set_boolean(&mut self, _vr: u32, value: bool) {
        self.panic_in_derivatives = value;
    }
    fn exit_initialization(&mut self, _: &mut dyn Log) -> ModelResult<()> {
        Ok(())
    }
    fn do_step(&mut self, _t: f64, _h: f64, _: &mut dyn Log) -> ModelResult<StepOutcome> {
        Err(ModelError::error("the ball is for Model Exchange"))
    }
    fn reset(&mut self) -> ModelResult<()> {
        *self = Self::instantiate(None)?;
        Ok(())
    }
    fn serialize(&self, w: &mut Writer) {
        w.f64(self.h);
        w.f64(self.v);
        w.f64(self.e);
    }
    fn deserialize(r: &mut Reader<'_>) -> Result<Self, SerialError> {
        Ok(Ball { h: r.f64()?, v: r.f64()?, e: r.f64()?, panic_in_derivatives: false })
    }
    fn model_exchange() -> Option<ModelExchangeInfo> {
        Some(ModelExchangeInfo { event_indicators: vec![("h".into(), "the height, m".into())] })
    }
}

impl ModelExchange for Ball {
    fn set_time(&mut self, _t: f64) {}
    fn set_continuous_states(&mut self, x: &[f64]) {
        (self.h, self.v) = (x[0], x[1]);
    }
    fn get_derivatives(&self, dx: &mut [f64]) {
        assert!(!self.panic_in_derivatives, "panic_in_derivatives is set");
        dx.copy_from_slice(&[self.v, -G]);
    }
    fn get_event_indicators(&self, z: &mut [f64]) {
        z[0] = self.h;
    }
    fn new_discrete_states(&mut self, _: &mut dyn Log) -> ModelResult<EventInfo> {
        if self.h <= 0.0 && self.v < 0.0 {
            self.h = 0.0;
            self.v *= -self.e;
            if self.v < 0.05 {
                return Ok(EventInfo { terminate: Some("the ball came to rest".into()), ..EventInfo::default() });
            }
            return Ok(EventInfo { values_changed: true, ..EventInfo::default() });
        }
        Ok(EventInfo::default())
    }
}

fn instantiate(ty: fmi2Type) -> fmi2Component {
    let cb = fmi2CallbackFunctions {
        logger: None,
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: std::ptr::null_mut(),
    };
    let guid = std::ffi::CString::new(Ball::info().guid).unwrap();
    unsafe { x::instantiate::<Ball>(c"ball".as_ptr(), ty, guid.as_ptr(), std::ptr::null(), &cb, 0, 0) }
}

fn initialised() -> fmi2Component {
    let c = instantiate(fmi2ModelExchange);
    assert!(!c.is_null());
    unsafe {
        assert_eq!(x::setup_experiment::<Ball>(c, 0, 0.0, 0.0, 0, 0.0), fmi2OK);
        assert_eq!(x::enter_initialization_mode::<Ball>(c), fmi2OK);
        assert_eq!(x::exit_initialization_mode::<Ball>(c), fmi2OK);
    }
    c
}

#[test]
fn model_description_has_model_exchange_and_derivatives() {
    let md = fmi::xml::model_description::<Ball>();
    assert!(md.contains("numberOfEventIndicators=\"1\""), "{md}");
    assert!(md.contains("<ModelExchange modelIdentifier=\"ball\""));
    assert!(md.contains("<CoSimulation modelIdentifier=\"ball\""));
    assert!(
        md.contains("<Real unit=\"m/s\" derivative=\"1\"/>") && md.contains("<Real unit=\"m/s2\" derivative=\"2\"/>")
    );
    let ders = &md[md.find("<Derivatives>").unwrap()..md.find("</Derivatives>").unwrap()];
    assert!(
        ders.contains("<Unknown index=\"2\" dependencies=\"2\"/>")
            && ders.contains("<Unknown index=\"3\" dependencies=\"\"/>")
    );
    let init = &md[md.find("<InitialUnknowns>").unwrap()..];
    assert!(init.contains("index=\"3\""), "a calculated derivative is an initial unknown");
    let page = fmi::docs::documentation_html::<Ball>();
    assert!(page.contains("Co-Simulation and Model Exchange") && page.contains("<h3>Event indicators</h3>"));
    assert!(page.contains("<code>h</code> (<code>der</code> = <code>v</code>)"), "{page}");
}

#[test]
fn the_ball_bounces_under_a_simple_master() {
    let c = initialised();
    let mut ei = fmi2EventInfo::default();
    let (mut xs, mut dx, mut z) = ([0.0; 2], [0.0; 2], [0.0; 1]);
    unsafe {
        assert_eq!(me::new_discrete_states::<Ball>(c, &mut ei), fmi2OK);
        assert_eq!(me::enter_continuous_time_mode::<Ball>(c), fmi2OK);
        let (mut t, h, mut bounces) = (0.0, 1e-4, 0);
        loop {
            assert_eq!(me::get_continuous_states::<Ball>(c, xs.as_mut_ptr(), 2), fmi2OK);
            assert_eq!(me::get_derivatives::<Ball>(c, dx.as_mut_ptr(), 2), fmi2OK);
            let next = [xs[0] + h * dx[0], xs[1] + h * dx[1]];
            t += h;
            assert_eq!(me::set_time::<Ball>(c, t), fmi2OK);
            assert_eq!(me::set_continuous_states::<Ball>(c, next.as_ptr(), 2), fmi2OK);
            let (mut enter, mut term) = (9, 9);
            assert_eq!(me::completed_integrator_step::<Ball>(c, 1, &mut enter, &mut term), fmi2OK);
            assert_eq!((enter, term), (fmi2False, fmi2False));
            assert_eq!(me::get_event_indicators::<Ball>(c, z.as_mut_ptr(), 1), fmi2OK);
            if z[0] <= 0.0 {
                assert_eq!(me::enter_event_mode::<Ball>(c), fmi2OK);
                assert_eq!(me::new_discrete_states::<Ball>(c, &mut ei), fmi2OK);
                if ei.terminateSimulation == fmi2True {
                    break;
                }
                assert_eq!(ei.valuesOfContinuousStatesChanged, fmi2True, "the bounce is a jump");
                bounces += 1;
                assert_eq!(me::enter_continuous_time_mode::<Ball>(c), fmi2OK);
            }
            assert!(t < 10.0, "the ball comes to rest ({bounces} bounces, x = {xs:?})");
        }
        assert!(bounces >= 5, "{bounces} bounces");
        assert_eq!(x::terminate::<Ball>(c), fmi2OK);
        x::free_instance::<Ball>(c);
    }
}

#[test]
fn the_state_machine_refuses_and_the_instance_stays_usable() {
    let c = initialised();
    let mut ei = fmi2EventInfo::default();
    let mut xs = [0.0; 2];
    unsafe {
        // Event Mode
        assert_eq!(me::set_continuous_states::<Ball>(c, xs.as_ptr(), 2), fmi2Error);
        assert_eq!(x::do_step::<Ball>(c, 0.0, 1e-3, 1), fmi2Error, "a co-simulation call on an ME instance");
        assert_eq!(me::get_continuous_states::<Ball>(c, std::ptr::null_mut(), 2), fmi2Error);
        assert_eq!(me::get_continuous_states::<Ball>(c, xs.as_mut_ptr(), 3), fmi2Error);
        assert_eq!(me::get_continuous_states::<Ball>(c, xs.as_mut_ptr(), 2), fmi2OK);
        assert_eq!(xs, [1.0, 0.0]);
        assert_eq!(me::new_discrete_states::<Ball>(c, &mut ei), fmi2OK);
        assert_eq!(me::enter_continuous_time_mode::<Ball>(c), fmi2OK);
        // Continuous-Time Mode
        assert_eq!(me::new_discrete_states::<Ball>(c, &mut ei), fmi2Error);
        assert_eq!(me::set_time::<Ball>(c, f64::NAN), fmi2Error);
        let bad = [f64::INFINITY, 0.0];
        assert_eq!(me::set_continuous_states::<Ball>(c, bad.as_ptr(), 2), fmi2Error);
        assert_eq!(me::get_continuous_states::<Ball>(c, xs.as_mut_ptr(), 2), fmi2OK);
        assert_eq!(xs, [1.0, 0.0], "refused calls change nothing");
        x::free_instance::<Ball>(c);
    }
    // ME calls on a co-simulation instance
    let cs = instantiate(fmi2CoSimulation);
    unsafe {
        assert_eq!(x::enter_initialization_mode::<Ball>(cs), fmi2OK);
        assert_eq!(x::exit_initialization_mode::<Ball>(cs), fmi2OK);
        assert_eq!(me::set_time::<Ball>(cs, 0.0), fmi2Error);
        assert_eq!(me::enter_event_mode::<Ball>(cs), fmi2Error);
        assert_eq!(me::get_event_indicators::<Ball>(cs, xs.as_mut_ptr(), 1), fmi2Error);
        x::free_instance::<Ball>(cs);
    }
}

#[test]
fn a_panic_in_the_model_is_fatal_and_does_not_unwind() {
    let c = initialised();
    let mut ei = fmi2EventInfo::default();
    let mut dx = [0.0; 2];
    let vr = 4u32;
    unsafe {
        assert_eq!(me::new_discrete_states::<Ball>(c, &mut ei), fmi2OK);
        assert_eq!(
            x::set_boolean::<Ball>(c, &vr, 1, &fmi2True),
            fmi2Error,
            "a fixed parameter after the initialisation"
        );
        x::free_instance::<Ball>(c);
    }
    let c = instantiate(fmi2ModelExchange);
    unsafe {
        assert_eq!(x::set_boolean::<Ball>(c, &vr, 1, &fmi2True), fmi2OK);
        assert_eq!(x::enter_initialization_mode::<Ball>(c), fmi2OK);
        assert_eq!(x::exit_initialization_mode::<Ball>(c), fmi2OK);
        let prev = std::panic::take_hook();
        std::panic::set_hook(Box::new(|_| {}));
        let s = me::get_derivatives::<Ball>(c, dx.as_mut_ptr(), 2);
        std::panic::set_hook(prev);
        assert_eq!(s, fmi2Fatal);
        assert_eq!(me::set_time::<Ball>(c, 0.0), fmi2Error, "only fmi2FreeInstance after Fatal");
        x::free_instance::<Ball>(c);
    }
}
