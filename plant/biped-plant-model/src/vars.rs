//! The plant FMU's variable table: every variable (name, causality, unit, start, description)
//! with its [`Slot`], in value-reference order. The one source of `modelDescription.xml`, the
//! documentation page and the getters' and setters' dispatch.

use std::sync::OnceLock;

use fmi::vars::{TableBuilder, Variable, VariableTable};
use plant::hybrid::DEFAULT_TOL;
use plant::params::WALKING_GAIT_X0;

use super::{default_params, split};

/// What a value reference stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Slot {
    Tau(usize),
    D(usize),
    Q(usize),
    Qd(usize),
    Phase,
    Step,
    Fallen,
    Failure,
    Energy,
    Fri,
    GrfT,
    GrfN,
    GrMoment,
    HipY,
    HipZ,
    ComY,
    ComZ,
    ToeY,
    LastEvent,
    CollisionTime,
    StepLength,
    Qc(usize),
    Qdc(usize),
    Mass(usize),
    Length(usize),
    Com(usize),
    Inertia(usize),
    K0,
    KM,
    Phi,
    G0,
    Mu,
    FallHeight,
    Q0(usize),
    Qd0(usize),
    Tol,
    /// Contact code of foot `i` (0 the stance foot, 1 the other): 0 air, 1 heel, 2 toe, 3 flat.
    Contact(usize),
    /// Normal ground force on foot `i`.
    NormalForce(usize),
    /// Tangential ground force on foot `i`.
    TangentialForce(usize),
    /// Centre of pressure of foot `i` along its sole from its heel.
    CentreOfPressure(usize),
    /// Initial contact code of foot `i` (-1: derived from the state).
    Contact0(usize),
    LandingTol,
    /// Acceleration of `q[i]` in the current mode: the derivative of the state `qd[i]` (Model
    /// Exchange).
    Qdd(usize),
}

const BODY: [&str; 6] =
    ["stance foot", "stance leg (thigh and shank, knee locked)", "torso", "swing thigh", "swing shank", "swing foot"];

const COM_FROM: [&str; 6] = [
    "from the stance toe (foot midpoint)",
    "from the hip along the stance leg",
    "from the hip along the torso",
    "from the hip along the swing thigh",
    "from the knee along the swing shank",
    "from the swing heel (foot midpoint)",
];

const JOINT: [&str; 6] = [
    "stance toe (unactuated)",
    "stance ankle",
    "hip, between stance leg and torso",
    "hip, between stance leg and swing thigh",
    "swing knee",
    "swing ankle",
];

const COORD: [&str; 6] = [
    "absolute angle of the stance foot (toe to heel) from the +Y axis along the slope; pi is flat",
    "stance ankle: stance leg relative to the stance foot",
    "torso relative to the stance leg",
    "swing thigh relative to the stance leg",
    "swing knee: shank relative to thigh (<= 0, flexes backwards only)",
    "swing ankle: swing foot (heel to toe) relative to the swing shank",
];

/// The slot table. A value reference is the index into this list.
pub fn slots() -> &'static [(Slot, Variable)] {
    static TABLE: OnceLock<Vec<(Slot, Variable)>> = OnceLock::new();
    TABLE.get_or_init(build_slots)
}

fn build_slots() -> Vec<(Slot, Variable)> {
    let p = default_params();
    let mut t = TableBuilder::new();
    for (i, joint) in JOINT.iter().enumerate() {
        let n = i + 1;
        let desc = if i == 0 {
            format!("Joint torque at the {joint}: has no effect, the toe is never actuated")
        } else {
            format!("Joint torque at the {joint} (joint {n}), acting on q[{n}]")
        };
        t.push(Slot::Tau(i), Variable::real_input(format!("tau[{n}]"), 0.0, Some("N.m"), desc));
    }
    for i in 0..6 {
        let n = i + 1;
        t.push(
            Slot::D(i),
            Variable::real_input(
                format!("d[{n}]"),
                0.0,
                Some("N.m"),
                format!("Disturbance torque on q[{n}] (eq 22, 28); unlike tau[1], d[1] acts"),
            ),
        );
    }
    for (i, coord) in COORD.iter().enumerate() {
        let n = i + 1;
        t.push(Slot::Q(i), Variable::real_output(format!("q[{n}]"), Some("rad"), format!("q{n}: {coord}")));
    }
    for i in 0..6 {
        let n = i + 1;
        t.push(Slot::Qd(i), Variable::real_output(format!("qd[{n}]"), Some("rad/s"), format!("Rate of q[{n}]")));
    }
    t.push(
        Slot::Phase,
        Variable::integer_output(
            "phase",
            "Sub-phase: 1 stance foot flat, 2 stance foot rotating (on its toe, or on its heel: see contact[1]), 3 single support with the swing knee locked; double support (both feet on the ground, see contact[2]): 4 with the other knee locked, 5 with it free",
        ),
    );
    t.push(Slot::Step, Variable::integer_output("step", "Steps so far: the legs' swaps, at the ground collision (the paper's) or when the rear foot lifts off in double support"));
    t.push(
        Slot::Fallen,
        Variable::boolean_output(
            "fallen",
            "True once the run ended in a failure (see failure); the FMU then reports fmi2Terminated",
        ),
    );
    t.push(
        Slot::Failure,
        Variable::integer_output("failure", "0 none, 1 fall, 2 swing-foot scuff, 3 stance-foot lift-off, 4 slip, 5 rotation about the heel, 6 heel-first contact, 7 infeasible impact"),
    );
    t.push(
        Slot::Energy,
        Variable::real_output(
            "E",
            Some("J"),
            "Total energy: kinetic + gravitational (slope frame, z = 0 at the ground) + ankle-spring potential",
        ),
    );
    t.push(
        Slot::Fri,
        Variable::real_output(
            "fri",
            Some("m"),
            "Foot Rotation Indicator along the slope from the stance toe (<= 0 under the foot, > 0 ahead of the toe)",
        ),
    );
    t.push(
        Slot::GrfT,
        Variable::real_output(
            "grf_t",
            Some("N"),
            "Ground reaction force on the stance foot, tangential (+Y, downhill)",
        ),
    );
    t.push(
        Slot::GrfN,
        Variable::real_output("grf_n", Some("N"), "Ground reaction force on the stance foot, normal (+Z)"),
    );
    t.push(
        Slot::GrMoment,
        Variable::real_output(
            "grm",
            Some("N.m"),
            "Ground reaction moment about the stance toe (zero while the foot rotates about the toe)",
        ),
    );
    t.push(Slot::HipY, Variable::real_output("hip_y", Some("m"), "Hip position along the slope (world slope frame)"));
    t.push(Slot::HipZ, Variable::real_output("hip_z", Some("m"), "Hip height above the ground"));
    t.push(Slot::ComY, Variable::real_output("com_y", Some("m"), "Centre of mass along the slope (world slope frame)"));
    t.push(Slot::ComZ, Variable::real_output("com_z", Some("m"), "Centre of mass height above the ground"));
    t.push(
        Slot::ToeY,
        Variable::real_discrete_output(
            "toe_y",
            Some("m"),
            "Stance toe position along the slope (world slope frame); jumps by the step length at each swap of the legs",
        ),
    );
    t.push(
        Slot::LastEvent,
        Variable::real_discrete_output(
            "t_event",
            Some("s"),
            "Time of the last event (a contact change, knee strike, ground collision or swap of the legs)",
        ),
    );
    t.push(
        Slot::CollisionTime,
        Variable::real_discrete_output(
            "t_collision",
            Some("s"),
            "Time of the last swap of the legs (the ground collision, or a lift-off in double support; the start time before the first)",
        ),
    );
    t.push(
        Slot::StepLength,
        Variable::real_discrete_output(
            "step_length",
            Some("m"),
            "Length of the last step: distance along the slope between the old and the new stance toe (0 before the first)",
        ),
    );
    for i in 0..6 {
        let n = i + 1;
        let desc = format!("q[{n}] just after the last swap of the legs (ground collision or lift-off, then relabelling; the initial q[{n}] before the first): a point of the Poincare section");
        t.push(Slot::Qc(i), Variable::real_discrete_output(format!("qc[{n}]"), Some("rad"), desc));
    }
    for i in 0..6 {
        let n = i + 1;
        let desc = format!("qd[{n}] just after the last swap of the legs (the initial qd[{n}] before the first)");
        t.push(Slot::Qdc(i), Variable::real_discrete_output(format!("qdc[{n}]"), Some("rad/s"), desc));
    }
    for (i, body) in BODY.iter().enumerate() {
        let n = i + 1;
        t.push(
            Slot::Mass(i),
            Variable::real_parameter(format!("m[{n}]"), p.m[i], Some("kg"), format!("Mass of the {body} (Table 1)"))
                .with_min(0.0),
        );
    }
    for (i, body) in BODY.iter().enumerate() {
        let n = i + 1;
        t.push(
            Slot::Length(i),
            Variable::real_parameter(format!("l[{n}]"), p.l[i], Some("m"), format!("Length of the {body} (Table 1)"))
                .with_min(0.0),
        );
    }
    for (i, (body, from)) in BODY.iter().zip(COM_FROM).enumerate() {
        let n = i + 1;
        let desc = format!("Centre of mass of the {body}, {from} (Table 1)");
        t.push(Slot::Com(i), Variable::real_parameter(format!("c[{n}]"), p.c[i], Some("m"), desc).with_min(0.0));
    }
    for (i, body) in BODY.iter().enumerate() {
        let n = i + 1;
        let desc = format!("Moment of inertia of the {body} about its centre of mass (Table 1)");
        t.push(
            Slot::Inertia(i),
            Variable::real_parameter(format!("I[{n}]"), p.inertia[i], Some("kg.m2"), desc).with_min(0.0),
        );
    }
    t.push(
        Slot::K0,
        Variable::real_parameter("K0", p.k0, Some("N.m"), "Ankle spring preload (eq 2: tau_M = K0 - KM*q2 on the stance ankle); default: the walking preset, paper -10"),
    );
    t.push(
        Slot::KM,
        Variable::real_parameter(
            "KM",
            p.km,
            Some("N.m/rad"),
            "Ankle spring stiffness (eq 2); default: the walking preset, paper 30",
        ),
    );
    t.push(Slot::Phi, Variable::real_parameter("phi", p.phi, Some("rad"), "Ground slope (downhill along +Y)"));
    t.push(Slot::G0, Variable::real_parameter("g0", p.g0, Some("m/s2"), "Gravitational acceleration").with_min(0.0));
    t.push(
        Slot::Mu,
        Variable::real_parameter("mu", p.mu, Some("1"), "Coulomb friction coefficient between stance foot and ground")
            .with_min(0.0),
    );
    t.push(
        Slot::FallHeight,
        Variable::real_parameter(
            "fall_height",
            p.fall_height,
            Some("m"),
            "The robot has fallen when the hip comes below this height",
        )
        .with_min(0.0),
    );
    // The default initial state: the walking gait's fixed point just after a ground collision,
    // so that the plant with the default controller FMU walks.
    let (q0, qd0) = split(&WALKING_GAIT_X0);
    for (i, &start) in q0.iter().enumerate() {
        let n = i + 1;
        t.push(
            Slot::Q0(i),
            Variable::real_parameter(format!("q0[{n}]"), start, Some("rad"), format!("Initial value of q[{n}]")),
        );
    }
    for (i, &start) in qd0.iter().enumerate() {
        let n = i + 1;
        t.push(
            Slot::Qd0(i),
            Variable::real_parameter(format!("qd0[{n}]"), start, Some("rad/s"), format!("Initial value of qd[{n}]")),
        );
    }
    t.push(
        Slot::Tol,
        Variable::real_parameter(
            "tol",
            DEFAULT_TOL,
            Some("1"),
            "Integrator tolerance (relative and absolute, Dormand-Prince 5(4))",
        )
        .with_min(0.0),
    );
    for (i, foot) in ["the stance foot", "the other foot"].iter().enumerate() {
        let n = i + 1;
        t.push(
            Slot::Contact(i),
            Variable::integer_output(
                format!("contact[{n}]"),
                format!("Points of {foot} on the ground: 0 in the air, 1 heel only, 2 toe only, 3 flat (heel and toe)"),
            ),
        );
    }
    for (i, foot) in ["the stance foot", "the other foot"].iter().enumerate() {
        let n = i + 1;
        t.push(
            Slot::NormalForce(i),
            Variable::real_output(
                format!("fn[{n}]"),
                Some("N"),
                format!("Normal ground force on {foot} (+Z; 0 in the air)"),
            ),
        );
        t.push(
            Slot::TangentialForce(i),
            Variable::real_output(
                format!("ft[{n}]"),
                Some("N"),
                format!("Tangential ground force on {foot} (+Y, downhill; 0 in the air)"),
            ),
        );
        t.push(
            Slot::CentreOfPressure(i),
            Variable::real_output(
                format!("cop[{n}]"),
                Some("m"),
                format!("Centre of pressure of {foot} along its sole from its heel (0 in the air)"),
            ),
        );
    }
    for (i, foot) in ["the stance foot", "the other foot"].iter().enumerate() {
        let n = i + 1;
        t.push(
            Slot::Contact0(i),
            Variable::integer_parameter(
                format!("contact0[{n}]"),
                -1,
                format!("Initial points of {foot} on the ground (codes of contact[{n}]); -1 derives them from q0, qd0 (every point on the ground at rest); a code the initial state does not satisfy is refused at initialisation"),
            ),
        );
    }
    t.push(
        Slot::LandingTol,
        Variable::real_parameter(
            "landing_tol",
            p.landing_tol,
            Some("m"),
            "Flat-landing tolerance: a foot touching down with one point lands flat (its other point strikes with it) if the other point is within this height of the ground, the paper's flat-foot collision; that point then stays off the ground, at rest normal to it, until it lands. 0: only points on the ground strike (toe-first landings are followed by a heel slap)",
        )
        .with_min(0.0),
    );
    for i in 0..6 {
        let n = i + 1;
        t.push(
            Slot::Qdd(i),
            Variable::real_local(
                format!("qdd[{n}]"),
                Some("rad/s2"),
                format!("Acceleration of q[{n}] in the current contact mode at the current inputs (0 where the mode holds q[{n}]): the derivative of the continuous state qd[{n}] in Model Exchange"),
            ),
        );
    }
    t.declare_dependencies(dependencies);
    // Model Exchange: the continuous state is (q, qd) whatever the mode; der(q[i]) = qd[i] and
    // der(qd[i]) = qdd[i], both 0 for a coordinate the mode holds
    t.declare_derivatives(|s| match *s {
        Slot::Qd(i) => Some(Slot::Q(i)),
        Slot::Qdd(i) => Some(Slot::Qd(i)),
        _ => None,
    });
    t.into_entries()
}

/// What an output or state derivative depends on, `(at a communication point or in
/// Continuous-Time Mode, in Initialization Mode)`, for `ModelStructure` (`None` for the knowns).
/// The knowns of the first are the inputs and (Model Exchange) the continuous states `q`, `qd`.
/// The state outputs (`q`, `qd`, the energy and the positions) depend on no input: the inputs act
/// through the integration; `q[i]` and `qd[i]` are the states themselves, the energy and the
/// positions functions of them. The ground forces and the accelerations `qdd` are the constrained
/// dynamics' at the current state and inputs: they depend on every torque that acts,
/// `tau[2..6]` and `d[1..6]` (`tau[1]`, the toe's, is ignored). The event records and the codes
/// are discrete (constant between events). In Initialization Mode the simulation does not exist
/// yet: `q`, `qd`, `qc`, `qdc` are the initial state's parameters and the other outputs constants
/// (0, phase 1), until `fmi2ExitInitializationMode` builds it.
fn dependencies(s: &Slot) -> Option<(Vec<Slot>, Vec<Slot>)> {
    let states = || (0..6).map(Slot::Q).chain((0..6).map(Slot::Qd));
    let acting = || (1..6).map(Slot::Tau).chain((0..6).map(Slot::D)).chain(states()).collect();
    Some(match *s {
        Slot::Q(i) => (vec![Slot::Q(i)], vec![Slot::Q0(i)]),
        Slot::Qd(i) => (vec![Slot::Qd(i)], vec![Slot::Qd0(i)]),
        Slot::Qc(i) => (vec![], vec![Slot::Q0(i)]),
        Slot::Qdc(i) => (vec![], vec![Slot::Qd0(i)]),
        Slot::Energy => (states().collect(), vec![]),
        Slot::HipY | Slot::HipZ | Slot::ComY | Slot::ComZ => ((0..6).map(Slot::Q).collect(), vec![]),
        Slot::Fri
        | Slot::GrfT
        | Slot::GrfN
        | Slot::GrMoment
        | Slot::NormalForce(_)
        | Slot::TangentialForce(_)
        | Slot::CentreOfPressure(_)
        | Slot::Qdd(_) => (acting(), vec![]),
        Slot::Phase
        | Slot::Step
        | Slot::Fallen
        | Slot::Failure
        | Slot::ToeY
        | Slot::LastEvent
        | Slot::CollisionTime
        | Slot::StepLength
        | Slot::Contact(_) => (vec![], vec![]),
        Slot::Tau(_)
        | Slot::D(_)
        | Slot::Mass(_)
        | Slot::Length(_)
        | Slot::Com(_)
        | Slot::Inertia(_)
        | Slot::K0
        | Slot::KM
        | Slot::Phi
        | Slot::G0
        | Slot::Mu
        | Slot::FallHeight
        | Slot::Q0(_)
        | Slot::Qd0(_)
        | Slot::Tol
        | Slot::Contact0(_)
        | Slot::LandingTol => return None,
    })
}

pub(crate) fn table() -> &'static VariableTable {
    static TABLE: OnceLock<VariableTable> = OnceLock::new();
    TABLE.get_or_init(|| VariableTable::new(slots().iter().map(|(_, v)| v.clone()).collect()))
}

pub(crate) fn slot(vr: u32) -> Slot {
    slots()[vr as usize].0
}
