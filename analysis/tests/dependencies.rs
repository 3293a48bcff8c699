//! The `ModelStructure` dependencies of the built FMUs, probed through the C ABI: at communication
//! points (`Outputs`) and in Initialization Mode (`InitialUnknowns`), every known is changed alone
//! and every unknown read again without a step. An unknown declared independent of a known never
//! changes with it, in any of the probed states; every input an unknown is declared to depend on
//! changes it in one of them at least. (The parameters an initial unknown is declared to depend on
//! are checked in the first direction only: the controller declares the parameters its law reads,
//! not each one's reach per joint.)
//!
//! The FMUs are built once per test run with `cargo xtask fmu` (`analysis::built_fmus`).

use analysis::built_fmus::fmu;
use fmi::import::{ExtractedFmu, Instance, ModelDescription, ScalarVariable, Status, Unknown};
use fmi::vars::{Causality, VarType};
use std::collections::BTreeSet;

/// A value, compared bit for bit.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Value {
    Real(u64),
    Integer(i32),
    Boolean(bool),
}

fn get(inst: &mut Instance, v: &ScalarVariable) -> Value {
    match v.ty {
        VarType::Real => Value::Real(inst.get_real(&[v.vr]).expect(&v.name)[0].to_bits()),
        VarType::Integer => Value::Integer(inst.get_integer(&[v.vr]).expect(&v.name)[0]),
        VarType::Boolean => Value::Boolean(inst.get_boolean(&[v.vr]).expect(&v.name)[0]),
        VarType::String => unreachable!("no String unknowns or knowns are probed"),
    }
}

fn set(inst: &mut Instance, v: &ScalarVariable, x: Value) -> Status {
    match x {
        Value::Real(b) => inst.set_real(&[v.vr], &[f64::from_bits(b)]),
        Value::Integer(i) => inst.set_integer(&[v.vr], &[i]),
        Value::Boolean(b) => inst.set_boolean(&[v.vr], &[b]),
    }
}

/// The changes tried on a known: a small and two large steps of a Real, the codes 1 to 3 (valid for
/// every Integer here: phases, laws, references, contact codes, step counts) of an Integer, the
/// other Boolean.
fn changes(x: Value) -> Vec<Value> {
    match x {
        Value::Real(b) => {
            let x = f64::from_bits(b);
            [0.05, -0.5, 1.5].map(|s| x + s * (1.0 + x.abs())).map(|y| Value::Real(y.to_bits())).to_vec()
        }
        Value::Integer(i) => (1..=3).filter(|&c| c != i).map(Value::Integer).collect(),
        Value::Boolean(b) => vec![Value::Boolean(!b)],
    }
}

/// Where the probe looks: the FMU's start values, set before the initialisation, the number of
/// 1 ms steps taken after it (`None`: the probe stays in Initialization Mode), and the inputs set
/// then.
struct Base {
    what: &'static str,
    start: Vec<(String, Value)>,
    steps: Option<usize>,
    then: Vec<(String, Value)>,
}

impl Base {
    fn new(what: &'static str, start: Vec<(String, Value)>, steps: Option<usize>) -> Self {
        Base { what, start, steps, then: vec![] }
    }
}

/// The (unknown, known) pairs, by 1-based index, of the changes seen.
type Seen = BTreeSet<(usize, usize)>;

/// Probes `unknowns` against `knowns` at one base; panics on a change of an unknown declared
/// independent of the known changed.
fn probe(fmu: &ExtractedFmu, base: &Base, unknowns: &[Unknown], knowns: &[usize]) -> Seen {
    let md = &fmu.model_description;
    let var = |i: usize| &md.variables[i - 1];
    let mut inst = Instance::new(fmu.load().unwrap(), "probe", &md.guid, Some(&fmu.resource_uri()), false).unwrap();
    assert_eq!(inst.setup_experiment(None, 0.0, None), Status::OK);
    for (name, x) in &base.start {
        assert_eq!(set(&mut inst, md.variable(name).expect(name), *x), Status::OK, "{}: {name}", base.what);
    }
    assert_eq!(inst.enter_initialization_mode(), Status::OK);
    if let Some(steps) = base.steps {
        assert_eq!(inst.exit_initialization_mode(), Status::OK, "{}: {:?}", base.what, inst.messages());
        for k in 0..steps {
            assert_eq!(inst.do_step(k as f64 * 1e-3, 1e-3, true), Status::OK, "{}", base.what);
        }
    }
    for (name, x) in &base.then {
        assert_eq!(set(&mut inst, md.variable(name).expect(name), *x), Status::OK, "{}: {name}", base.what);
    }
    let read = |inst: &mut Instance| unknowns.iter().map(|u| get(inst, var(u.index))).collect::<Vec<_>>();
    let before = read(&mut inst);
    let mut seen = Seen::new();
    for &k in knowns {
        let x = get(&mut inst, var(k));
        for y in changes(x) {
            let st = set(&mut inst, var(k), y);
            if st == Status::Error && matches!(y, Value::Integer(_)) {
                // an Integer code outside the variable's range (`qp` has 0, 1, 2): refused, as it
                // must be, and nothing changed
                assert_eq!(read(&mut inst), before, "{}: {} refused but outputs changed", base.what, var(k).name);
                continue;
            }
            assert_eq!(st, Status::OK, "{}: {}", base.what, var(k).name);
            for (u, (a, b)) in unknowns.iter().zip(before.iter().zip(read(&mut inst))) {
                if *a == b {
                    continue;
                }
                let declared = u.dependencies.as_ref().is_none_or(|d| d.contains(&k));
                assert!(
                    declared,
                    "{} ({}): {} is declared independent of {} but changed with it ({a:?} -> {b:?})",
                    md.model_name,
                    base.what,
                    var(u.index).name,
                    var(k).name
                );
                seen.insert((u.index, k));
            }
            assert_eq!(set(&mut inst, var(k), x), Status::OK);
            assert_eq!(read(&mut inst), before, "{}: {} set back gives the same unknowns", base.what, var(k).name);
        }
    }
    seen
}

/// Probes every base and checks that each declared dependency on an input was seen.
fn check(id: &str, bases: &[Base]) {
    let Some(path) = fmu(id) else { return };
    let fmu = ExtractedFmu::open_temp(&path).unwrap();
    let md: &ModelDescription = &fmu.model_description;
    let index = |pred: &dyn Fn(&ScalarVariable) -> bool| -> Vec<usize> {
        md.variables.iter().enumerate().filter(|(_, v)| pred(v)).map(|(i, _)| i + 1).collect()
    };
    let inputs = index(&|v| v.causality == Causality::Input);
    let init_knowns = index(&|v| v.causality == Causality::Input || v.initial == Some(fmi::vars::Initial::Exact));
    for (list, what) in [(&md.outputs, "output"), (&md.initial_unknowns, "initial unknown")] {
        for u in list {
            assert!(
                u.dependencies.is_some(),
                "{id}: {what} {} declares no dependencies",
                md.variables[u.index - 1].name
            );
        }
    }
    let (mut at_steps, mut at_init) = (Seen::new(), Seen::new());
    for b in bases {
        match b.steps {
            Some(_) => at_steps.extend(probe(&fmu, b, &md.outputs, &inputs)),
            None => at_init.extend(probe(&fmu, b, &md.initial_unknowns, &init_knowns)),
        }
    }
    for (list, seen, what) in [
        (&md.outputs, &at_steps, "at a communication point"),
        (&md.initial_unknowns, &at_init, "in Initialization Mode"),
    ] {
        let mut missing = Vec::new();
        for u in list {
            for &k in u.dependencies.iter().flatten().filter(|k| inputs.contains(k)) {
                if !seen.contains(&(u.index, k)) {
                    missing.push(format!("{} on {}", md.variables[u.index - 1].name, md.variables[k - 1].name));
                }
            }
        }
        assert!(missing.is_empty(), "{id}: declared {what} but never seen: {missing:?}");
    }
}

fn reals(v: impl IntoIterator<Item = (String, f64)>) -> Vec<(String, Value)> {
    v.into_iter().map(|(n, x)| (n, Value::Real(x.to_bits()))).collect()
}

/// Section 4.2's pose with the other knee flexed by 0.3 rad, the other thigh and foot turned to put
/// that foot flat on the ground again: both feet flat, the other knee free (phase 5).
fn knee_free_double_support() -> [f64; 12] {
    use plant::kinematics::{position, BodyPoint};
    let p = plant::Params::walking_preset();
    let mut x = analysis::experiment::ZERO_VELOCITY_X0;
    let height = |x: &[f64; 12], b| position(&p, &std::array::from_fn(|i| x[i]), b)[1];
    for b in [BodyPoint::SwingHeel, BodyPoint::SwingToe] {
        assert!(height(&x, b).abs() < 1e-12, "the rest pose's other foot is flat on the ground");
    }
    x[4] -= 0.3;
    // q4 puts the heel on the ground, then q6 the toe (bisection on a bracket of +-0.5 rad)
    for (i, b) in [(3, BodyPoint::SwingHeel), (5, BodyPoint::SwingToe)] {
        let (mut lo, mut hi) = (x[i] - 0.5, x[i] + 0.5);
        let mut below = |q: f64| {
            x[i] = q;
            height(&x, b) < 0.0
        };
        let lo_below = below(lo);
        assert_ne!(lo_below, below(hi), "the height changes sign over the bracket");
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if below(mid) == lo_below {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        below(0.5 * (lo + hi));
    }
    x
}

/// The plant in single support on its toe (the walking gait's fixed point, at the start and 0.2 s
/// later with zero torques), flat on its stance foot with the knee free (the `upright` gait's fixed
/// point), and in double support: at rest on both flat feet (section 4.2's pose), the same on the
/// stance toe alone, and on the stance foot and the other heel with that knee free.
#[test]
fn plant_dependencies_are_exact() {
    let walk = reals(analysis::walking::walking_plant_start());
    let start = |x: [f64; 12], contact: Option<[i32; 2]>| {
        let mut v = walk.clone();
        v.extend(reals(analysis::walking::initial_state_names().into_iter().zip(x)));
        for (i, c) in contact.into_iter().flatten().enumerate() {
            v.push((format!("contact0[{}]", i + 1), Value::Integer(c)));
        }
        v
    };
    let rest = analysis::experiment::ZERO_VELOCITY_X0;
    let upright = controller::gaits::builtin("upright").unwrap();
    let mut flat = reals(upright.plant_start());
    flat.extend(start(upright.fixed_point, None).into_iter().skip(walk.len()));
    check(
        "biped_plant",
        &[
            Base::new("initialisation", walk.clone(), None),
            Base::new("initialisation at rest", start(rest, Some([3, 3])), None),
            Base::new("walking fixed point", walk.clone(), Some(0)),
            Base::new("0.2 s after it", walk.clone(), Some(200)),
            Base::new("upright fixed point", flat, Some(0)),
            Base::new("at rest on both feet", start(rest, Some([3, 3])), Some(0)),
            Base::new("at rest, stance toe and other foot", start(rest, Some([2, 3])), Some(0)),
            Base::new("other knee free", start(knee_free_double_support(), Some([3, 3])), Some(0)),
        ],
    );
}

/// The controller's three laws at the walking gait's fixed point (its inputs there): PD and gravity
/// compensation in the paper's form and with the swing-leg loops (gait `probe`), the hold law before
/// and after its latch, and the hybrid law with a basin so small that it tracks the H-infinity
/// reference (a step taken, so that a new `step` input is a new step).
#[test]
fn controller_dependencies_are_exact() {
    let inputs_at = |x: &[f64; 12], phase: i32| {
        let mut v = reals(
            (0..6).map(|i| (format!("q[{}]", i + 1), x[i])).chain((0..6).map(|i| (format!("qd[{}]", i + 1), x[6 + i]))),
        );
        v.push(("phase".into(), Value::Integer(phase)));
        v
    };
    let inputs = inputs_at(&plant::WALKING_GAIT_X0, 2);
    let with = |extra: Vec<(String, Value)>| inputs.iter().cloned().chain(extra).collect::<Vec<_>>();
    let law = |l: i32| vec![("law".to_string(), Value::Integer(l))];
    // phi0 != phi: the gravity compensation acts
    let compensated = reals([("phi0".to_string(), 0.0)]);
    // and its toe term beyond the paper (on the toe at the walking fixed point)
    let toe = reals([("gc_toe".to_string(), 1.0)]);
    let probe_gait = reals(controller::gaits::builtin("probe").unwrap().controller_start());
    // the slope schedule beyond the paper (phi below phi0: it moves the torso set point and, with
    // the probe's swing loops on, the thigh target)
    let scheduled = [
        probe_gait.clone(),
        reals([("phi0".to_string(), 0.1), ("theta4d_slope".to_string(), 8.0), ("hip_b_slope".to_string(), -1.5)]),
    ]
    .concat();
    // off the cycle (q[3] 0.2 rad from it) with a basin of 20 mrad: H-infinity (time-indexed, so that
    // a new plan differs)
    let mut off = plant::WALKING_GAIT_X0;
    off[2] += 0.2;
    // and the torque allocation on the H-infinity law (its status an output)
    let basin = [
        law(2),
        reals([("C".to_string(), 0.02)]),
        vec![("reference".into(), Value::Integer(1)), ("qp".into(), Value::Integer(1))],
    ]
    .concat();
    let hybrid = [inputs_at(&off, 2), basin.clone()].concat();
    // on it: PD until a change of q leaves the basin; after a step off it and back on it, H-infinity
    // until a new step
    let on_cycle = [inputs.clone(), basin].concat();
    let back = Base { then: inputs.clone(), ..Base::new("law 2 back on the cycle", hybrid.clone(), Some(1)) };
    let rest = [inputs_at(&analysis::experiment::ZERO_VELOCITY_X0, 4), law(3)].concat();
    let flexed = [inputs_at(&knee_free_double_support(), 5), law(3)].concat();
    check(
        "biped_controller",
        &[
            Base::new("initialisation, law 1", with(compensated.clone()), None),
            Base::new("initialisation, the toe term", with([compensated.clone(), toe.clone()].concat()), None),
            Base::new("initialisation, gait probe", with(probe_gait.clone()), None),
            Base::new("initialisation, the slope schedule", with(scheduled.clone()), None),
            Base::new("initialisation, law 3", with(law(3)), None),
            Base::new("initialisation, law 3 at rest", rest.clone(), None),
            Base::new("law 1", with(compensated.clone()), Some(0)),
            Base::new(
                "law 1, phase 3",
                [with(compensated.clone()), vec![("phase".into(), Value::Integer(3))]].concat(),
                Some(0),
            ),
            Base::new("law 1, the toe term", with([compensated.clone(), toe.clone()].concat()), Some(0)),
            Base::new(
                "law 1, the toe term, phase 3",
                [with([compensated.clone(), toe].concat()), vec![("phase".into(), Value::Integer(3))]].concat(),
                Some(0),
            ),
            Base::new("gait probe", with(probe_gait), Some(0)),
            Base::new("the slope schedule", with(scheduled), Some(0)),
            Base::new("law 3 before its latch", with(law(3)), Some(0)),
            Base::new("law 3 at rest", rest.clone(), Some(0)),
            Base::new("law 3 latched", with(law(3)), Some(1)),
            Base::new("law 2", hybrid.clone(), Some(0)),
            Base::new("law 2 after a step", hybrid, Some(1)),
            Base::new("law 2 on the cycle", on_cycle, Some(0)),
            back,
            Base::new("law 3, other knee flexed", flexed, Some(0)),
        ],
    );
}
