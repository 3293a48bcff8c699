//! The controller FMU's variable table: one row per variable, its value reference the row's index, and the range checks of its Integer variables.

use super::{LAW_HOLD, LAW_HYBRID, LAW_PD};
use controller::hold::HoldGains;
use controller::hybrid::{HybridParams, ReferenceKind};
use controller::params::ControllerParams;
use fmi::model::{ModelError, ModelResult};
use fmi::vars::{TableBuilder, Variable, VariableTable};
use std::sync::OnceLock;

/// What a value reference stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Slot {
    Q(usize),
    Qd(usize),
    Phase,
    Step,
    Tau(usize),
    Mode,
    ThetaTorso,
    ThetaSwingFoot,
    ETorso,
    TauGc(usize),
    Kp4,
    Kd4,
    Kp6,
    Kd6,
    Theta4d,
    Theta6d,
    Phi,
    Phi0,
    GravityCompensation,
    GcToe,
    Mass(usize),
    Length(usize),
    Com(usize),
    Inertia(usize),
    G0,
    Law,
    BasinC,
    Reference,
    Distance,
    HinfPhases,
    KpHold,
    KdHold,
    K0,
    KM,
    TauFf(usize),
    HoldSupport,
    /// The swing-leg loops' parameter `i` (`controller::swing::PARAMETERS`).
    Swing(usize),
    /// The slope schedule's rate `i` (`controller::slope_schedule::PARAMETERS`).
    SlopeSchedule(usize),
    /// The supervisor's start mode on or off (`start`).
    StartEnabled,
    /// The start law's parameter `i` (`controller::start::PARAMETERS`).
    Start(usize),
    /// Which laws the torque allocation takes (`qp`, `controller::allocation::AllocationScope`).
    Qp,
    /// The allocation's limit `i` (`controller::allocation::AllocationParams::NAMES`).
    Allocation(usize),
    /// The supervisor's hand-back distance (`C_out`).
    BasinCOut,
    /// What the torque allocation did at this communication point (`allocation`).
    AllocationStatus,
    /// Steps of the walking law after the start's first step (`start_settle`).
    StartSettle,
}

const BODY: [&str; 6] = ["stance foot", "stance leg", "torso", "swing thigh", "swing shank", "swing foot"];

const COM_FROM: [&str; 6] = [
    "from the stance toe (foot midpoint)",
    "from the hip along the stance leg",
    "from the hip along the torso",
    "from the hip along the swing thigh",
    "from the knee along the swing shank",
    "from the swing heel (foot midpoint)",
];

const TAU: [&str; 6] = [
    "Torque at the stance toe: always 0, the toe is never actuated",
    "Torque at the stance ankle (q[2]): law 1, gravity compensation only; law 3, the hold PD plus its feedforward",
    "Torque between stance leg and torso (q[3]): law 1, the torso PD of eq 15 (the paper's tau4) plus gravity compensation; law 3, the hold PD plus its feedforward",
    "Torque between stance leg and swing thigh (q[4]): law 1, gravity compensation only; law 3, the hold PD plus its feedforward",
    "Torque at the swing knee (q[5]): law 1, gravity compensation only, 0 while the knee is locked (phases 3 and 4); law 3, the hold PD plus its feedforward",
    "Torque at the swing ankle (q[6]): law 1, the swing-foot PD of eq 15 plus gravity compensation; law 3, the hold PD plus its feedforward",
];

/// Extra unit of the derivative gains.
pub(crate) const GAIN_D_UNIT: &str = "N.m.s/rad";

/// The slot table. A value reference is the index into this list.
pub fn slots() -> &'static [(Slot, Variable)] {
    static TABLE: OnceLock<Vec<(Slot, Variable)>> = OnceLock::new();
    TABLE.get_or_init(build_slots)
}

fn build_slots() -> Vec<(Slot, Variable)> {
    let p = ControllerParams::default();
    let mut t = TableBuilder::new();
    for i in 0..6 {
        let n = i + 1;
        t.push(
            Slot::Q(i),
            Variable::real_input(
                format!("q[{n}]"),
                0.0,
                Some("rad"),
                format!("Plant coordinate q{n} (connect to the plant's output q[{n}])"),
            ),
        );
    }
    for i in 0..6 {
        let n = i + 1;
        t.push(
            Slot::Qd(i),
            Variable::real_input(
                format!("qd[{n}]"),
                0.0,
                Some("rad/s"),
                format!("Rate of q[{n}] (connect to the plant's output qd[{n}])"),
            ),
        );
    }
    t.push(
        Slot::Phase,
        Variable::integer_input(
            "phase",
            1,
            "Plant sub-phase (connect to the plant's phase): 1 stance foot flat, knee free; 2 stance foot rotating (on its toe or heel), knee free; 3 single support, swing knee locked; 4 double support, other knee locked; 5 double support, other knee free. Laws 1 and 2 read 4 as 3 and 5 as 2 (the gravity-compensated joints: no knee in 3 and 4; the supervisor: before the knee strike in 1, 2, 5); law 3 ignores it. Other values are refused",
        ),
    );
    t.push(
        Slot::Step,
        Variable::integer_input("step", 0, "Plant step count (connect to the plant's step): the hybrid supervisor (law 2) recognises a new step by its change; not used by law 1"),
    );
    for (i, desc) in TAU.iter().enumerate() {
        t.push(Slot::Tau(i), Variable::real_output(format!("tau[{}]", i + 1), Some("N.m"), *desc));
    }
    t.push(
        Slot::Mode,
        Variable::integer_output("mode", "Law acting now: 1 PD (eq 15) + gravity compensation (eq 18); 2 nonlinear H-infinity tracking (law 2, chosen by the supervisor); 3 the hold law (law 3); 4 the supervisor's start mode (law 2, parameter start)"),
    );
    t.push(
        Slot::ThetaTorso,
        Variable::real_output(
            "theta_torso",
            Some("rad"),
            "Absolute torso angle q1+q2+q3 from +Y (the paper's theta4), wrapped to (-pi, pi]",
        ),
    );
    t.push(
        Slot::ThetaSwingFoot,
        Variable::real_output("theta_swing_foot", Some("rad"), "Absolute swing-foot angle q1+q2+q4+q5+q6 (heel to toe) from +Y, wrapped to (-pi, pi]; 0 is parallel to the ground"),
    );
    t.push(
        Slot::ETorso,
        Variable::real_output(
            "e_torso",
            Some("rad"),
            "Torso set-point error theta4d - theta_torso, wrapped to (-pi, pi]",
        ),
    );
    for i in 0..6 {
        let n = i + 1;
        let toe = if i == 0 { "; always 0 (unactuated toe)" } else { "" };
        let desc = format!("Gravity-compensation part of tau[{n}]: g(q; phi) - g(q; phi0) on the compensated joints (eq 18), 0 when phi = phi0, gravity_compensation is false or law = 3{toe}");
        t.push(Slot::TauGc(i), Variable::real_output(format!("tau_gc[{n}]"), Some("N.m"), desc));
    }
    t.push(
        Slot::Kp4,
        Variable::real_parameter("Kp4", p.kp4, Some("N.m/rad"), "Torso PD proportional gain (eq 15; paper 150)")
            .with_min(0.0),
    );
    t.push(
        Slot::Kd4,
        Variable::real_parameter("Kd4", p.kd4, Some(GAIN_D_UNIT), "Torso PD derivative gain (eq 15; paper 100)")
            .with_min(0.0),
    );
    t.push(
        Slot::Kp6,
        Variable::real_parameter("Kp6", p.kp6, Some("N.m/rad"), "Swing-foot PD proportional gain (eq 15; paper 80)")
            .with_min(0.0),
    );
    t.push(
        Slot::Kd6,
        Variable::real_parameter("Kd6", p.kd6, Some(GAIN_D_UNIT), "Swing-foot PD derivative gain (eq 15; paper 10)")
            .with_min(0.0),
    );
    t.push(
        Slot::Theta4d,
        Variable::real_parameter(
            "theta4d",
            p.torso_setpoint,
            Some("rad"),
            "Torso set point: absolute torso angle q1+q2+q3 (1.75 rad walks with the reference gait; the paper's 80 deg = 1.3963 rad does not)",
        ),
    );
    t.push(
        Slot::Theta6d,
        Variable::real_parameter(
            "theta6d",
            p.theta6_setpoint,
            Some("rad"),
            "Swing-foot set point: absolute swing-foot angle (0 = parallel to the ground)",
        ),
    );
    t.push(
        Slot::Phi,
        Variable::real_parameter("phi", p.phi, Some("rad"), "Actual ground slope (set it equal to the plant's phi)"),
    );
    t.push(
        Slot::Phi0,
        Variable::real_parameter(
            "phi0",
            p.phi0,
            Some("rad"),
            "Slope the gait was designed for; the gravity compensation makes the robot feel this slope (eq 16-18)",
        ),
    );
    t.push(
        Slot::GravityCompensation,
        Variable::boolean_parameter(
            "gravity_compensation",
            true,
            "Apply the gravity compensation of eq 18 (exact in phase 1, inexact by the unactuated toe term in phases 2 and 3 with the foot rotating)",
        ),
    );
    let m = &p.model;
    let copy = "the controller's model copy, used by the gravity compensation; may differ from the plant's";
    for (i, body) in BODY.iter().enumerate() {
        t.push(
            Slot::Mass(i),
            Variable::real_parameter(
                format!("m[{}]", i + 1),
                m.m[i],
                Some("kg"),
                format!("Mass of the {body} ({copy})"),
            )
            .with_min(0.0),
        );
    }
    for (i, body) in BODY.iter().enumerate() {
        t.push(
            Slot::Length(i),
            Variable::real_parameter(
                format!("l[{}]", i + 1),
                m.l[i],
                Some("m"),
                format!("Length of the {body} ({copy})"),
            )
            .with_min(0.0),
        );
    }
    for (i, (body, from)) in BODY.iter().zip(COM_FROM).enumerate() {
        let desc = format!("Centre of mass of the {body}, {from} ({copy})");
        t.push(Slot::Com(i), Variable::real_parameter(format!("c[{}]", i + 1), m.c[i], Some("m"), desc).with_min(0.0));
    }
    for (i, body) in BODY.iter().enumerate() {
        let desc = format!("Moment of inertia of the {body} about its centre of mass ({copy})");
        t.push(
            Slot::Inertia(i),
            Variable::real_parameter(format!("I[{}]", i + 1), m.inertia[i], Some("kg.m2"), desc).with_min(0.0),
        );
    }
    t.push(
        Slot::G0,
        Variable::real_parameter("g0", m.g0, Some("m/s2"), format!("Gravitational acceleration ({copy})"))
            .with_min(0.0),
    );
    let h = HybridParams::default();
    t.push(
        Slot::Law,
        Variable::integer_parameter(
            "law",
            LAW_PD,
            "Control law: 1 PD + gravity compensation (eq 15-18); 2 hybrid (eq 27 supervisor, nonlinear H-infinity tracking before the knee strike; needs the resources hinf_gains.json and a limit cycle made with the controller's parameters: limit_cycle.json, the default gait's, or cycles/NAME.json, a named gait's); 3 hold (standing: PD with Kp_hold, Kd_hold on every actuated joint toward the pose latched at the first fmi2DoStep, plus that pose's static torques, tau_ff; ignores phase and step)",
        ),
    );
    t.push(
        Slot::BasinC,
        Variable::real_parameter(
            "C",
            h.c,
            Some("rad"),
            "Basin size of eq 27 (law 2): H-infinity when the distance to the limit cycle exceeds C (paper 0.15)",
        )
        .with_min(0.0),
    );
    t.push(
        Slot::Reference,
        Variable::integer_parameter(
            "reference",
            h.reference.code(),
            "H-infinity reference (law 2): 1 a quintic per joint from the departure state to the cycle's knee-strike state; 2 the cycle from its nearest sample plus a quintic taking the departure error to zero at the knee strike; 3 as 2, indexed by the stance leg's absolute angle q1+q2 instead of time",
        ),
    );
    t.push(
        Slot::Distance,
        Variable::real_output(
            "distance",
            Some("rad"),
            "Eq 27: distance of q to the nearest limit-cycle sample (law 2; 0 with law 1)",
        ),
    );
    t.push(
        Slot::HinfPhases,
        Variable::integer_output("hinf_phases", "Number of H-infinity phases started since the initialisation (law 2)"),
    );
    // appended after the hybrid law's rows, so that every earlier value reference stays
    let g = HoldGains::default();
    t.push(
        Slot::KpHold,
        Variable::real_parameter(
            "Kp_hold",
            g.kp,
            Some("N.m/rad"),
            "Hold law (law 3): proportional gain on every actuated joint q[2..6] toward the latched pose",
        )
        .with_min(0.0),
    );
    t.push(
        Slot::KdHold,
        Variable::real_parameter(
            "Kd_hold",
            g.kd,
            Some(GAIN_D_UNIT),
            "Hold law (law 3): derivative gain on every actuated joint rate qd[2..6]",
        )
        .with_min(0.0),
    );
    t.push(
        Slot::K0,
        Variable::real_parameter(
            "K0",
            m.k0,
            Some("N.m"),
            format!("Ankle spring preload, tau_M = K0 - KM*q2 ({copy}; also used by the hold law's feedforward and the H-infinity computed torque; set it equal to the plant's K0)"),
        ),
    );
    t.push(
        Slot::KM,
        Variable::real_parameter(
            "KM",
            m.km,
            Some("N.m/rad"),
            format!("Ankle spring stiffness ({copy}; also used by the hold law's feedforward and the H-infinity computed torque; set it equal to the plant's KM)"),
        ),
    );
    for i in 0..6 {
        let n = i + 1;
        let toe = if i == 0 { "; always 0 (unactuated toe)" } else { "" };
        let desc = format!("Feedforward part of tau[{n}] under the hold law (law 3): the static torques of the latched pose (both feet flat by the controller's model copy: double support, both centres of pressure at mid-sole; else the flat-foot single-support gravity torques); 0 with laws 1 and 2{toe}");
        t.push(Slot::TauFf(i), Variable::real_output(format!("tau_ff[{n}]"), Some("N.m"), desc));
    }
    t.push(
        Slot::HoldSupport,
        Variable::integer_output(
            "hold_support",
            "Which static torques the hold law's feedforward is (law 3): 1 both feet flat, centres of pressure at mid-sole, other knee free; 2 the same with the other knee locked (the knee-free problem had no solution); 3 flat stance foot alone (gravity torques); 0 with laws 1 and 2",
        ),
    );
    for (i, (name, unit, desc)) in controller::swing::PARAMETERS.iter().enumerate() {
        let v = Variable::real_parameter(
            *name,
            p.swing.values()[i],
            Some(*unit),
            format!("{desc}; beyond the paper, see docs/results.md section 6"),
        );
        let v = match *name {
            "hip_h" | "hip_c" | "knee_switch" => v,
            "knee_flex" => v.with_max(0.0),
            _ => v.with_min(0.0),
        };
        t.push(Slot::Swing(i), v);
    }
    // after every earlier row: their value references stay
    t.push(
        Slot::GcToe,
        Variable::real_parameter(
            "gc_toe",
            p.gc_toe,
            Some("1"),
            "Gain (0 to 1) of the toe term beyond the paper: while the stance foot rotates about its toe, the joint torques that cancel, in least squares, the accelerations the missing toe term of eq 18 causes (0: eq 18 alone)",
        )
        .with_min(0.0)
        .with_max(1.0),
    );
    for (i, (name, unit, desc)) in controller::slope_schedule::PARAMETERS.iter().enumerate() {
        let v = Variable::real_parameter(
            *name,
            p.slope_schedule.values()[i],
            Some(*unit),
            format!("{desc}; beyond the paper, see docs/results.md section 6"),
        );
        t.push(Slot::SlopeSchedule(i), v);
    }
    // the start mode (after every earlier row: their value references stay)
    let st = h.start;
    t.push(
        Slot::StartEnabled,
        Variable::boolean_parameter(
            "start",
            st.enabled,
            "Start mode of the hybrid supervisor (law 2), beyond the paper: at its first call, from rest (every rate within 1e-6) in double support (phase 4 or 5) with the other foot ahead of the stance foot (the rear foot as the stance foot: the section 4.2 pose relabelled), a double-support law moves the weight onto the front foot and lifts the rear foot (parameters start_*, Kp_start, Kd_start; controller::start), then the walking law (law 1) for the first step, then the supervisor of eq 27; mode is 4 while it acts",
        ),
    );
    for (i, (name, unit, desc)) in controller::start::PARAMETERS.iter().enumerate() {
        let v = Variable::real_parameter(*name, st.values()[i], Some(*unit), *desc);
        let v = match *name {
            "start_torso" => v.with_min(-1.0).with_max(1.0),
            "start_push" | "start_release" | "start_pull" => v.with_min(0.0).with_max(1.0),
            _ => v.with_min(0.0),
        };
        t.push(Slot::Start(i), v);
    }
    // the torque allocation (after every earlier row)
    let a = h.allocation;
    t.push(
        Slot::Qp,
        Variable::integer_parameter(
            "qp",
            a.apply.code(),
            "Torque allocation of the hybrid controller (law 2), beyond the paper: 0 off (the paper's laws); 1 the H-infinity computed torque; 2 every law of the supervisor (H-infinity and PD + gravity compensation). The allocated torques are the nearest (in sum((tau_i - tau_law_i)/tau_max)^2) whose contact forces on the controller's model copy, in the contact set of phase and q, keep each foot's friction ratio within mu_c, the stance foot's normal force at least f_min, a flat foot's centre of pressure cop_margin ahead of its heel, and every torque within tau_max (a QP; the least-violating torques where none meets them; controller::allocation)",
        ),
    );
    let docs = [
        ("1", "Torque allocation (qp > 0): friction ratio |F_t|/F_n allowed at each foot, below the plant's mu"),
        ("N", "Torque allocation (qp > 0): least normal force on the stance foot"),
        ("m", "Torque allocation (qp > 0): least distance of a flat foot's centre of pressure from its heel (the foot may roll onto its toe)"),
        ("N.m", "Torque allocation (qp > 0): largest joint torque"),
    ];
    for (i, (name, (unit, desc))) in controller::allocation::AllocationParams::NAMES.iter().zip(docs).enumerate() {
        t.push(Slot::Allocation(i), Variable::real_parameter(*name, a.values()[i], Some(unit), desc).with_min(0.0));
    }
    t.push(
        Slot::BasinCOut,
        Variable::real_parameter(
            "C_out",
            h.c_out,
            Some("rad"),
            "Hand-back distance of the supervisor (law 2), beyond the paper: an H-infinity phase hands back to PD + gravity compensation as soon as the distance to the limit cycle falls below C_out (hysteresis below C); 0, the paper's rule, keeps it to the knee strike",
        )
        .with_min(0.0),
    );
    t.push(
        Slot::AllocationStatus,
        Variable::integer_output(
            "allocation",
            "What the torque allocation (qp) did to tau at this point: 0 it did not act (law not 2, qp = 0, or the law acting is outside qp's scope); 1 the law's torques met every condition and are unchanged; 2 moved by the QP to the nearest that meet them; 3 no torque within tau_max meets them all, the least-violating; 4 the model could not be evaluated, the law's torques clamped to tau_max",
        ),
    );
    t.push(
        Slot::StartSettle,
        Variable::integer_parameter(
            "start_settle",
            h.settle_steps,
            "Start mode of the hybrid supervisor (law 2), beyond the paper: the walking law (law 1) acts this many steps more after the start's first step, while the start's transient settles, before the supervisor of eq 27 reads the distance (0 or more)",
        ),
    );
    t.declare_dependencies(dependencies);
    t.into_entries()
}

/// What an output depends on, `(at a communication point, in Initialization Mode)`, for
/// `ModelStructure` (`None` for the knowns). Every law is direct feedthrough: the torques depend
/// on the current `q`, `qd`, `phase` (the gravity-compensated joints, the swing loops, the
/// supervisor) and `step` (the hybrid supervisor's new step); `tau[1]` and its parts are always 0.
/// The angles depend on the coordinates they add up. In Initialization Mode the hybrid law does not
/// exist yet (it is built at `fmi2ExitInitializationMode`, law 2 acts as law 1 until then), so
/// `step` does not act; of the parameters, each output lists those its law reads (all of a law's,
/// not each one's reach per joint).
fn dependencies(s: &Slot) -> Option<(Vec<Slot>, Vec<Slot>)> {
    let q = |idx: &[usize]| idx.iter().map(|&i| Slot::Q(i)).collect::<Vec<_>>();
    let all_q = || q(&[0, 1, 2, 3, 4, 5]);
    let state = || all_q().into_iter().chain((0..6).map(Slot::Qd)).collect::<Vec<_>>();
    let model = || {
        let bodies = (0..6).flat_map(|i| [Slot::Mass(i), Slot::Length(i), Slot::Com(i)]);
        bodies.chain([Slot::G0, Slot::Phi, Slot::Law]).collect::<Vec<_>>()
    };
    // the union of the parts, each slot once
    let cat = |parts: &[Vec<Slot>]| {
        let mut u: Vec<Slot> = Vec::new();
        for s in parts.concat() {
            if !u.contains(&s) {
                u.push(s);
            }
        }
        u
    };
    // the toe term solves with the mass matrix: the inertias too
    let gravity = || {
        cat(&[model(), (0..6).map(Slot::Inertia).collect(), vec![Slot::Phi0, Slot::GravityCompensation, Slot::GcToe]])
    };
    // the hold law's statics solve with the mass matrix: the inertias enter its rounding
    let hold = || cat(&[model(), (0..6).map(Slot::Inertia).collect(), vec![Slot::K0, Slot::KM]]);
    // the slope schedule moves the torso set point and the thigh target with phi - phi0
    let schedule = || {
        let rates = (0..controller::slope_schedule::PARAMETERS.len()).map(Slot::SlopeSchedule);
        cat(&[vec![Slot::Phi, Slot::Phi0], rates.collect()])
    };
    let laws = || {
        let pd = [Slot::Kp4, Slot::Kd4, Slot::Kp6, Slot::Kd6, Slot::Theta4d, Slot::Theta6d, Slot::KpHold, Slot::KdHold];
        let swing = (0..controller::swing::PARAMETERS.len()).map(Slot::Swing);
        cat(&[gravity(), hold(), pd.to_vec(), swing.collect(), schedule()])
    };
    let torso = [0, 1, 2];
    let swing_foot = [0, 1, 3, 4, 5];
    Some(match *s {
        Slot::Tau(0) | Slot::TauGc(0) | Slot::TauFf(0) | Slot::HinfPhases => (vec![], vec![]),
        Slot::Tau(i) => {
            // laws 1 and 3 in Initialization Mode: the rates of the PD loops on each joint (the hold
            // law's own rate; the torso's, the swing thigh's, the swing foot's absolute rates), the
            // phase of the knee (its compensation and its swing loop)
            let rates: &[usize] = match i {
                1 => &[1],
                2 => &torso,
                3 => &[0, 1, 3],
                4 => &[4],
                _ => &swing_foot,
            };
            // the phase: the knee's compensation and swing loop, and the toe term on every joint
            let initial = cat(&[all_q(), rates.iter().map(|&j| Slot::Qd(j)).collect(), vec![Slot::Phase], laws()]);
            (cat(&[state(), vec![Slot::Phase, Slot::Step]]), initial)
        }
        Slot::Mode => (cat(&[all_q(), vec![Slot::Phase, Slot::Step]]), vec![Slot::Law]),
        Slot::ThetaTorso => (q(&torso), q(&torso)),
        Slot::ThetaSwingFoot => (q(&swing_foot), q(&swing_foot)),
        Slot::ETorso => {
            (q(&torso), cat(&[q(&torso), vec![Slot::Theta4d, Slot::Phi, Slot::Phi0, Slot::SlopeSchedule(0)]]))
        }
        // the gravity torque of a joint: of the bodies beyond it (the torso's alone at the hip's torso
        // joint, the swing leg's at its joints); the knee is compensated in some phases only; the
        // toe term (`gc_toe`, phases 2 and 3) moves every actuated joint with every angle (the mass
        // matrix) and the phase
        Slot::TauGc(_) => (cat(&[all_q(), vec![Slot::Phase]]), cat(&[all_q(), vec![Slot::Phase], gravity()])),
        Slot::Distance => (all_q(), vec![]),
        // the status moves with the positions (the contact set, the H-infinity phase's start and its
        // torques' reach of the cone), the phase and the step; the rates' terms move the forces by
        // too little to change it (probed: analysis/tests/dependencies.rs)
        Slot::AllocationStatus => (cat(&[all_q(), vec![Slot::Phase, Slot::Step]]), vec![]),
        Slot::TauFf(_) => (all_q(), cat(&[all_q(), hold()])),
        // which statics: the feet's places (not the torso's angle, which moves no contact point and
        // only loads the joints; no torso angle changes the support of the rest pose)
        Slot::HoldSupport => (q(&swing_foot), cat(&[q(&swing_foot), hold()])),
        Slot::Q(_)
        | Slot::Qd(_)
        | Slot::Phase
        | Slot::Step
        | Slot::Kp4
        | Slot::Kd4
        | Slot::Kp6
        | Slot::Kd6
        | Slot::Theta4d
        | Slot::Theta6d
        | Slot::Phi
        | Slot::Phi0
        | Slot::GravityCompensation
        | Slot::GcToe
        | Slot::Mass(_)
        | Slot::Length(_)
        | Slot::Com(_)
        | Slot::Inertia(_)
        | Slot::G0
        | Slot::Law
        | Slot::BasinC
        | Slot::Reference
        | Slot::KpHold
        | Slot::KdHold
        | Slot::K0
        | Slot::KM
        | Slot::Swing(_)
        | Slot::SlopeSchedule(_)
        | Slot::StartEnabled
        | Slot::Start(_)
        | Slot::Qp
        | Slot::Allocation(_)
        | Slot::BasinCOut
        | Slot::StartSettle => return None,
    })
}

pub(crate) fn table() -> &'static VariableTable {
    static TABLE: OnceLock<VariableTable> = OnceLock::new();
    TABLE.get_or_init(|| VariableTable::new(slots().iter().map(|(_, v)| v.clone()).collect()))
}

pub(crate) fn slot(vr: u32) -> Slot {
    slots()[vr as usize].0
}

/// Refuses an Integer value out of its variable's range.
pub(crate) fn check_integer(s: Slot, x: i32) -> ModelResult<()> {
    match s {
        Slot::Law if ![LAW_PD, LAW_HYBRID, LAW_HOLD].contains(&x) => Err(ModelError::error(format!(
            "law must be 1 (PD + gravity compensation), 2 (hybrid) or 3 (hold), got {x}"
        ))),
        Slot::Reference if ReferenceKind::from_code(x).is_none() => Err(ModelError::error(format!(
            "reference must be 1 (quintic), 2 (cycle blend) or 3 (phase-indexed cycle blend), got {x}"
        ))),
        Slot::StartSettle if !(0..=1000).contains(&x) => {
            Err(ModelError::error(format!("start_settle must be 0 to 1000 steps, got {x}")))
        }
        Slot::Qp if controller::allocation::AllocationScope::from_code(x).is_none() => Err(ModelError::error(format!(
            "qp must be 0 (off), 1 (the H-infinity law) or 2 (every law of the supervisor), got {x}"
        ))),
        Slot::Phase if !controller::phase::is_valid(x) => {
            Err(ModelError::error(format!("phase must be 1 to 5 (the plant's phase output), got {x}")))
        }
        _ => Ok(()),
    }
}
