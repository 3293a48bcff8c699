//! What a gait is measured by: one closed-loop step from the section, its event order, flat-foot fraction, swing clearance, torso angle and peak torques.

use crate::inprocess::{Law, MAX_STEP_TIME};
use cosim::CoSim;
use plant::kinematics::{self, BodyPoint};
use plant::{AdvanceToEvent, Biped, EventKind, Params};
use serde::Serialize;

/// Sampling interval of [`measure_step`], s.
pub const METRIC_DT: f64 = 5e-4;

/// Start of the clearance window, as a fraction of the step (the "10 % of the swing").
pub const CLEARANCE_FROM: f64 = 0.1;

/// The measures of one step of a gait (see [`measure_step`]).
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct StepMetrics {
    /// Time from the start to the next exchange of the feet (collision or leg swap), s.
    pub period: f64,
    /// The events of the step in order, by name (`foot_rotation`, `heel_contact`, `knee_strike`,
    /// `touchdown`, `lift_off`, `ground_collision`, `leg_swap`), with their times from the start.
    pub events: Vec<(String, f64)>,
    /// The paper's event order: stance foot flat at the start (or its heel coming down first, as
    /// a landing foot settles flat), then the heel rises, then the knee strikes, then the swing
    /// foot lands (and no other event before the landing).
    pub paper_event_order: bool,
    /// Share of the step with the stance foot flat (both its points on the ground), 0 to 1.
    pub flat_foot_fraction: f64,
    /// Lowest height of the swing foot (the lower of its heel and toe, on the plant's kinematics)
    /// from [`CLEARANCE_FROM`] of the step to the knee strike, m (`-inf` with no knee strike).
    pub min_clearance: f64,
    /// Time of [`StepMetrics::min_clearance`] from the start, s.
    pub t_min_clearance: f64,
    /// Time mean of the absolute torso angle `|q1 + q2 + q3|` from the slope, degrees (90 upright).
    pub torso_mean_deg: f64,
    /// Peak |torque| of the controller on joints 1..6 over the step, N m (joint 1, the toe, is 0).
    pub peak_torque: [f64; 6],
    /// Peak friction ratio `|F_t| / F_n` of a foot on the ground over the step (slip at the
    /// plant's `mu`, 0.8 by default).
    pub peak_friction: f64,
    /// Step length (the new stance toe from the old), m.
    pub step_length: f64,
    /// Why the step did not end in an exchange of the feet, if it did not.
    pub failure: Option<String>,
}

fn event_name(k: EventKind) -> &'static str {
    match k {
        EventKind::FootRotation => "foot_rotation",
        EventKind::HeelContact => "heel_contact",
        EventKind::KneeStrike => "knee_strike",
        EventKind::GroundCollision => "ground_collision",
        EventKind::Touchdown => "touchdown",
        EventKind::LiftOff => "lift_off",
        EventKind::LegSwap => "leg_swap",
        EventKind::Failure(_) => "failure",
    }
}

/// A step being measured: samples and events fed by a run (in process or through the FMUs), the
/// measures computed at its end ([`StepTrace::finish`]).
#[derive(Clone, Debug, Default)]
pub struct StepTrace {
    events: Vec<(String, f64)>,
    /// (t, lowest swing-foot point) samples: the clearance window is known only at the end.
    heights: Vec<(f64, f64)>,
    last: Option<(f64, bool, f64)>,
    flat_time: f64,
    torso_integral: f64,
    peak_torque: [f64; 6],
    peak_friction: f64,
}

/// The largest `|F_t| / F_n` of the two feet's `[tangential, normal]` forces, over the feet that
/// carry a normal force.
pub fn friction_ratio(feet: &[[f64; 2]; 2]) -> f64 {
    feet.iter().filter(|f| f[1] > 1e-9).map(|f| f[0].abs() / f[1]).fold(0.0, f64::max)
}

impl StepTrace {
    /// A sample at `t`: the lowest swing-foot point (m), whether the stance foot is flat (over the
    /// interval from the previous sample to this one: the state at its start is what counts), the
    /// absolute torso angle (deg), the torques acting and the friction ratio ([`friction_ratio`]).
    pub fn sample(&mut self, t: f64, low: f64, flat: bool, torso_deg: f64, tau: &[f64; 6], friction: f64) {
        self.peak_friction = self.peak_friction.max(friction);
        if let Some((t0, flat0, torso0)) = self.last {
            if flat0 {
                self.flat_time += t - t0;
            }
            self.torso_integral += 0.5 * (torso_deg + torso0) * (t - t0);
        }
        self.last = Some((t, flat, torso_deg));
        self.heights.push((t, low));
        for (peak, t) in self.peak_torque.iter_mut().zip(tau) {
            *peak = peak.max(t.abs());
        }
    }

    /// An event at `t` (the names of [`StepMetrics::events`]).
    pub fn event(&mut self, name: &str, t: f64) {
        self.events.push((name.into(), t));
    }

    /// The measures of a step that started at 0 with the stance foot flat or not (`flat_at_start`)
    /// and ended at `period` (`NaN` and a `failure` if it did not end in an exchange of the feet).
    pub fn finish(self, period: f64, step_length: f64, flat_at_start: bool, failure: Option<String>) -> StepMetrics {
        let t_end = self.last.map_or(0.0, |l| l.0);
        let mut m = StepMetrics {
            period,
            events: self.events,
            paper_event_order: false,
            flat_foot_fraction: if t_end > 0.0 { self.flat_time / t_end } else { 0.0 },
            min_clearance: f64::NEG_INFINITY,
            t_min_clearance: f64::NAN,
            torso_mean_deg: if t_end > 0.0 { self.torso_integral / t_end } else { f64::NAN },
            peak_torque: self.peak_torque,
            peak_friction: self.peak_friction,
            step_length,
            failure,
        };
        let t_knee = m.events.iter().find(|(n, _)| n == "knee_strike").map(|e| e.1);
        if let (Some(tk), None) = (t_knee, &m.failure) {
            let from = CLEARANCE_FROM * m.period;
            let (mut lo, mut at) = (f64::INFINITY, f64::NAN);
            for &(t, h) in self.heights.iter().filter(|(t, _)| *t >= from && *t <= tk) {
                if h < lo {
                    (lo, at) = (h, t);
                }
            }
            (m.min_clearance, m.t_min_clearance) = (lo, at);
        }
        // a landing foot that settles flat (its heel coming down just after the exchange) starts the
        // flat phase
        let settles = m.events.first().is_some_and(|e| e.0 == "heel_contact");
        let names: Vec<&str> = m.events.iter().skip(usize::from(settles)).map(|e| e.0.as_str()).collect();
        m.paper_event_order = m.failure.is_none()
            && (flat_at_start || settles)
            && names.len() >= 3
            && names[0] == "foot_rotation"
            && names[1] == "knee_strike"
            && matches!(names[2], "ground_collision" | "touchdown");
        m
    }
}

/// Runs one in-process step of `law` on `plant` from `x` (a state just after an exchange of the
/// feet) and measures it: with `hold = None` the continuous loop sampled every [`METRIC_DT`],
/// with `Some(dt)` the torques held over each communication step `dt` from `t = 0` (the FMUs'
/// zero-order hold) sampled at those points; and at every event.
pub fn measure_step(plant: &Params, law: &Law, x: &[f64; 12], tol: f64, hold: Option<f64>) -> StepMetrics {
    let (mut q, mut qd) = ([0.0; 6], [0.0; 6]);
    q.copy_from_slice(&x[..6]);
    qd.copy_from_slice(&x[6..]);
    let mut tr = StepTrace::default();
    let mut b = match Biped::new(plant.clone(), q, qd, tol) {
        Ok(b) => b,
        Err(e) => return tr.finish(f64::NAN, f64::NAN, false, Some(format!("{}: {}", e.name, e.message))),
    };
    b.drain_events();
    let toe0 = b.state.toe_y;
    let flat_at_start = b.state.contact.stance_code() == 3;
    let sample = |tr: &mut StepTrace, b: &Biped| {
        let low = b.point_position(BodyPoint::SwingHeel)[1].min(b.point_position(BodyPoint::SwingToe)[1]);
        let tau = law.torques(&b.state.q, &b.state.qd, b.phase());
        let friction = friction_ratio(&b.contact_forces(&tau, &[0.0; 6]).foot);
        tr.sample(b.state.t, low, b.state.contact.stance_code() == 3, torso_deg(&b.state.q), &tau, friction);
    };
    sample(&mut tr, &b);
    let dt = hold.unwrap_or(METRIC_DT);
    let mut k = 1u64;
    let mut held = law.torques(&b.state.q, &b.state.qd, b.phase());
    loop {
        let phase = b.phase();
        let t_next = k as f64 * dt;
        let mut input = |_t: f64, q: &[f64; 6], qd: &[f64; 6]| {
            (if hold.is_some() { held } else { law.torques(q, qd, phase) }, [0.0; 6])
        };
        let r = b.advance_to_event(t_next, &mut input);
        let t = b.state.t;
        sample(&mut tr, &b);
        let failure = match r {
            Ok(AdvanceToEvent::Event(k @ (EventKind::GroundCollision | EventKind::LegSwap))) => {
                tr.event(event_name(k), t);
                return tr.finish(t, b.state.toe_y - toe0, flat_at_start, None);
            }
            Ok(AdvanceToEvent::Event(k)) => {
                tr.event(event_name(k), t);
                continue;
            }
            Ok(AdvanceToEvent::Reached) => {
                k += 1;
                held = law.torques(&b.state.q, &b.state.qd, b.phase());
                if t <= MAX_STEP_TIME {
                    continue;
                }
                format!("no exchange of the feet within {MAX_STEP_TIME} s")
            }
            Ok(AdvanceToEvent::Stuck { t, reason }) => format!("integration stopped at {t:.6} s: {reason:?}"),
            Err(f) => format!("{} at t = {:.6} s", f.describe(), t),
        };
        return tr.finish(f64::NAN, f64::NAN, flat_at_start, Some(failure));
    }
}

/// Runs one step through the FMUs from `x` (initialising `cosim` there) and measures it on the
/// plant's kinematics (`geometry`: its segment lengths, [`crate::plot::plant_geometry`]), sampled
/// at every communication step. The events are read from the plant's `contact[1]`, `contact[2]`,
/// `phase` and `step` outputs; the torques from the controller's `tau[i]` and the forces from the
/// plant's `ft[i]`, `fn[i]` after the exchange at each point.
pub fn measure_cosim_step(cosim: &mut CoSim, geometry: &Params, x: &[f64; 12]) -> Result<StepMetrics, String> {
    cosim.initialize(Some(x.as_slice()))?;
    let read = |c: &CoSim| -> Result<(i32, i32, i32, i32), String> {
        Ok((
            c.plant_integer("contact[1]")?,
            c.plant_integer("contact[2]")?,
            c.plant_integer("phase")?,
            c.plant_integer("step")?,
        ))
    };
    // the controller's torques and the plant's forces at a communication point are those after
    // its exchange (the one the next step would make)
    let sample = |c: &mut CoSim, tr: &mut StepTrace, stance: i32| -> Result<(), String> {
        c.exchange()?;
        let q: [f64; 6] = std::array::from_fn(|i| c.plant_real(&format!("q[{}]", i + 1)).unwrap_or(f64::NAN));
        // the ground under the stance foot's point in contact: its toe, or its heel alone
        let base = if stance == 1 { -kinematics::position(geometry, &q, BodyPoint::StanceHeel)[1] } else { 0.0 };
        let z = |bp| kinematics::position(geometry, &q, bp)[1] + base;
        let low = z(BodyPoint::SwingHeel).min(z(BodyPoint::SwingToe));
        let mut tau = [0.0; 6];
        if c.has_controller() {
            for (i, t) in tau.iter_mut().enumerate() {
                *t = c.controller_real(&format!("tau[{}]", i + 1))?;
            }
        }
        let force = |i: usize| -> Result<[f64; 2], String> {
            Ok([c.plant_real(&format!("ft[{i}]"))?, c.plant_real(&format!("fn[{i}]"))?])
        };
        let friction = friction_ratio(&[force(1)?, force(2)?]);
        tr.sample(c.time(), low, stance == 3, torso_deg(&q), &tau, friction);
        Ok(())
    };
    let mut tr = StepTrace::default();
    let (mut stance, mut other, mut phase, step0) = read(cosim)?;
    let flat_at_start = stance == 3;
    sample(cosim, &mut tr, stance)?;
    loop {
        let st = cosim.step()?;
        let (s, o, p, step) = read(cosim)?;
        let t = cosim.time();
        let failure = match st {
            cosim::StepStatus::Terminated { reason, .. } => Some(reason),
            _ if t > MAX_STEP_TIME => Some(format!("no exchange of the feet within {MAX_STEP_TIME} s")),
            _ => None,
        };
        if let Some(f) = failure {
            sample(cosim, &mut tr, s)?;
            return Ok(tr.finish(f64::NAN, f64::NAN, flat_at_start, Some(f)));
        }
        if step > step0 {
            let t_ex = cosim.plant_real("t_collision")?;
            tr.event(if other != 0 { "leg_swap" } else { "ground_collision" }, t_ex);
            return Ok(tr.finish(t_ex, cosim.plant_real("step_length")?, flat_at_start, None));
        }
        if s != stance {
            match (stance, s) {
                (2, 3) => tr.event("heel_contact", t),
                (3, 2) => tr.event("foot_rotation", t),
                _ => tr.event("lift_off", t),
            }
        }
        if o != other {
            tr.event(if o > other { "touchdown" } else { "lift_off" }, t);
        }
        if phase != p && matches!(p, 3 | 4) && !matches!(phase, 3 | 4) {
            tr.event("knee_strike", t);
        }
        (stance, other, phase) = (s, o, p);
        sample(cosim, &mut tr, s)?;
    }
}

/// The absolute torso angle `|q1 + q2 + q3|` from the slope, degrees.
pub fn torso_deg(q: &[f64; 6]) -> f64 {
    plant::impact::wrap_pi(q[0] + q[1] + q[2]).abs().to_degrees()
}
