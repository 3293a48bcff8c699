//! The runner of `tests/domains.rs`: simulates a scenario through `Biped::advance_to_event` on a
//! grid of sample times and measures the invariants listed there (power balance, contacts held,
//! normal forces on entry, kinetic energy at impacts, body points at the legs' swap).

use std::collections::BTreeMap;

use plant::dynamics::Model;
use plant::hybrid::*;
use plant::kinematics::{self, abs_angles, BodyPoint};
use plant::multicontact::{contact_residual, point_kin, ContactPoint, ContactSet, NX};
use plant::params::Params;

/// Integrator tolerance of every run.
pub const TOL: f64 = 1e-12;
/// Sample step, s (a sixteenth of it, then doubling, right after each event).
pub const DT: f64 = 2.5e-4;

/// The inputs `(t, q, qd) -> (tau, d)` of a scenario (a pure function: also evaluated for the power).
pub type Ctl = Box<dyn Fn(f64, &[f64; 6], &[f64; 6]) -> ([f64; 6], [f64; 6]) + Send + Sync>;

/// `p` with the stance leg's `c2`, `I2` those of the other leg's thigh and shank combined.
pub fn consistent(mut p: Params) -> Params {
    p.c[1] = (p.m[3] * p.c[3] + p.m[4] * (p.l[3] + p.c[4])) / (p.m[3] + p.m[4]);
    p.inertia[1] =
        p.inertia[3] + p.m[3] * (p.c[3] - p.c[1]).powi(2) + p.inertia[4] + p.m[4] * (p.l[3] + p.c[4] - p.c[1]).powi(2);
    p
}

/// The mechanical power of the inputs, `tau . qd + d . qd` with `tau[0] = 0`.
fn power(tau: &[f64; 6], d: &[f64; 6], qd: &[f64; 6]) -> f64 {
    (1..6).map(|i| tau[i] * qd[i]).sum::<f64>() + (0..6).map(|i| d[i] * qd[i]).sum::<f64>()
}

/// Kinetic energy from the world velocities of the segments' centres of mass (base velocity from
/// `base_world`) and the absolute angular rates.
fn kinetic(b: &Biped) -> f64 {
    let p = &b.params;
    let (q, qd) = (b.state.q, b.state.qd);
    let (_, vb) = b.base_world();
    let thd = abs_angles(&qd);
    (0..6)
        .map(|k| {
            let v = kinematics::velocity(p, &q, &qd, BodyPoint::Com(k));
            let (vy, vz) = (v[0] + vb[0], v[1] + vb[1]);
            0.5 * p.m[k] * (vy * vy + vz * vz) + 0.5 * p.inertia[k] * thd[k] * thd[k]
        })
        .sum()
}

/// The floating-base state `(x, xd)` of the biped in the world (base = stance toe, from `base_world`).
fn world_state(b: &Biped) -> ([f64; NX], [f64; NX]) {
    let (pos, vel) = b.base_world();
    let mut x = [0.0; NX];
    let mut xd = [0.0; NX];
    x[..2].copy_from_slice(&pos);
    xd[..2].copy_from_slice(&vel);
    x[2..].copy_from_slice(&b.state.q);
    xd[2..].copy_from_slice(&b.state.qd);
    (x, xd)
}

/// World position and velocity of a body point (the floating-base kinematics).
fn body_point(b: &Biped, bp: BodyPoint) -> ([f64; 2], [f64; 2]) {
    let (_, vb) = b.base_world();
    let v = kinematics::velocity(&b.params, &b.state.q, &b.state.qd, bp);
    (b.point_position(bp), [v[0] + vb[0], v[1] + vb[1]])
}

/// The body point of a contact point.
fn contact_body_point(cp: ContactPoint) -> BodyPoint {
    plant::multicontact::points::body_point(cp)
}

/// The contact point that a point becomes when the legs swap roles.
fn swapped(cp: ContactPoint) -> ContactPoint {
    match cp {
        ContactPoint::StanceHeel => ContactPoint::OtherHeel,
        ContactPoint::StanceToe => ContactPoint::OtherToe,
        ContactPoint::OtherHeel => ContactPoint::StanceHeel,
        ContactPoint::OtherToe => ContactPoint::StanceToe,
    }
}

/// A continuous mode as a key: (stance code, other code, knee locked).
pub type ModeKey = (u8, u8, bool);

fn mode_key(b: &Biped) -> ModeKey {
    let s = b.contact_set();
    (s.stance_code(), s.other_code(), b.state.knee == Knee::Locked)
}

pub fn mode_name(k: &ModeKey) -> String {
    let foot = |c: u8| ["air", "heel", "toe", "flat"][c as usize];
    format!("{}/{} (stance {}, other {}), knee {}", k.0, k.1, foot(k.0), foot(k.1), if k.2 { "locked" } else { "free" })
}

/// One sample of a quadrature segment.
#[derive(Clone, Copy)]
struct Sample {
    t: f64,
    e: f64,
    p: f64,
}

/// Per-mode measurements.
#[derive(Default, Clone)]
pub struct ModeStats {
    /// Time spent in the mode, s.
    pub time: f64,
    /// Worst `|dE - W|` within one of its segments, J.
    pub balance: f64,
}

/// What a run measured.
#[derive(Default)]
pub struct Report {
    pub name: String,
    /// Energy scale `max (T + |V|)`, J.
    pub scale: f64,
    /// Worst `|E(t) - E(t0) - W(t0, t)|` over the impact-free spans, J.
    pub balance: f64,
    pub modes: BTreeMap<ModeKey, ModeStats>,
    /// Worst height, tangential drift and speed of a point in contact, and knee rate if locked.
    pub height: f64,
    pub drift: f64,
    pub speed: f64,
    /// Smallest normal force of a point in the set on entering it (after every event, and at the
    /// start if no guard is violated there), N; and `m g`, N.
    pub entry_normal: f64,
    pub weight: f64,
    /// Largest kinetic-energy change at an impact (after - before), J, and the number of impacts.
    pub ke_gain: f64,
    pub impacts: usize,
    /// Largest change of a body point's world position and velocity at a legs' swap, and their number.
    pub swap_pos: f64,
    pub swap_vel: f64,
    /// The largest speed of a compared body point at a swap, m/s.
    pub swap_speed: f64,
    pub swaps: usize,
    /// The events, in order.
    pub events: Vec<(f64, EventKind)>,
    /// How the run ended.
    pub end: String,
}

impl Report {
    pub fn print(&self) {
        println!("== {}: end {}", self.name, self.end);
        println!(
            "   power balance {:.2e} J = {:.2e} of the energy scale {:.1} J; contacts: |z| {:.2e} m, drift {:.2e} m, speed {:.2e} m/s",
            self.balance,
            self.balance / self.scale,
            self.scale,
            self.height,
            self.drift,
            self.speed
        );
        println!(
            "   min normal force on entry {:.3e} N; {} impact(s), worst kinetic energy change {:.3e} J; {} swap(s), worst position change {:.2e} m, velocity {:.2e} m/s",
            self.entry_normal, self.impacts, self.ke_gain, self.swaps, self.swap_pos, self.swap_vel
        );
        for (k, s) in &self.modes {
            println!("   {:<40} {:>8.4} s, balance {:.2e} rel", mode_name(k), s.time, s.balance / self.scale);
        }
        let evs: Vec<String> = self.events.iter().map(|(t, k)| format!("{t:.4} {k:?}")).collect();
        println!("   events: {}", evs.join(", "));
    }
}

/// Gauss-Legendre nodes and weights on `[-1, 1]` (4 points: exact for degree 7).
const GL4: [(f64, f64); 4] = [
    (-0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
    (-0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
];

/// The work `int_{t0}^{tk} P dt` at every sample of a segment: each interval by the interpolating
/// polynomial through (up to) six neighbouring samples, integrated exactly.
fn cumulative_work(s: &[Sample]) -> Vec<f64> {
    let n = s.len();
    let m = n.min(6);
    let mut out = vec![0.0; n];
    for i in 0..n.saturating_sub(1) {
        let st = (i as isize - 2).clamp(0, (n - m) as isize) as usize;
        let nodes = &s[st..st + m];
        let (a, b) = (s[i].t, s[i + 1].t);
        let mut w = 0.0;
        for (x, wt) in GL4 {
            let t = 0.5 * (a + b) + 0.5 * (b - a) * x;
            let mut val = 0.0;
            for j in 0..m {
                let mut l = 1.0;
                for k in 0..m {
                    if k != j {
                        l *= (t - nodes[k].t) / (nodes[j].t - nodes[k].t);
                    }
                }
                val += l * nodes[j].p;
            }
            w += wt * val;
        }
        out[i + 1] = out[i] + 0.5 * (b - a) * w;
    }
    out
}

/// The state just before an event at `te`, from `prev` (the state of the last sample): a copy
/// advanced to `te - delta` (no event on the way) and extrapolated to `te` by its accelerations.
fn pre_event(prev: &Biped, te: f64, ctl: &Ctl) -> Biped {
    if te <= prev.state.t {
        return prev.clone(); // the event came at the start of the call (a mode entry)
    }
    let mut input = |t: f64, q: &[f64; 6], qd: &[f64; 6]| ctl(t, q, qd);
    for delta in [1e-9, 1e-8, 1e-7, 1e-6] {
        let mut c = prev.clone();
        let t1 = te - delta;
        if t1 <= prev.state.t {
            continue;
        }
        if c.advance_to_event(t1, &mut input) != Ok(AdvanceToEvent::Reached) || !c.drain_events().is_empty() {
            continue;
        }
        let (tau, d) = ctl(c.state.t, &c.state.q, &c.state.qd);
        let a = c.accelerations(&tau, &d);
        let dt = te - c.state.t;
        for i in 0..6 {
            c.state.q[i] += c.state.qd[i] * dt + 0.5 * a[i] * dt * dt;
            c.state.qd[i] += a[i] * dt;
        }
        c.state.t = te;
        return c;
    }
    panic!("no event-free approach to the event at {te}");
}

/// The body points compared at the legs' swap: `(before, after)` pairs of world positions and
/// velocities (old stance foot = new other foot; the old other knee is the point of the new stance
/// leg `l4` from the hip, and the new other knee that of the old stance leg).
fn swap_pairs(pre: &Biped, post: &Biped) -> Vec<(String, ([f64; 2], [f64; 2]), ([f64; 2], [f64; 2]))> {
    use BodyPoint as B;
    let pairs = [
        (B::StanceToe, B::SwingToe),
        (B::StanceHeel, B::SwingHeel),
        (B::Hip, B::Hip),
        (B::TorsoTop, B::TorsoTop),
        (B::SwingHeel, B::StanceHeel),
        (B::SwingToe, B::StanceToe),
        (B::Com(0), B::Com(5)),
        (B::Com(2), B::Com(2)),
        (B::Com(5), B::Com(0)),
    ];
    let mut out: Vec<_> =
        pairs.iter().map(|&(a, b)| (format!("{a:?} -> {b:?}"), body_point(pre, a), body_point(post, b))).collect();
    // a point of the stance leg `s` from the hip (the leg is rigid there): hip - s e(th2)
    let on_stance_leg = |b: &Biped, s: f64| {
        let (h, hv) = body_point(b, B::Hip);
        let th = abs_angles(&b.state.q);
        let thd = abs_angles(&b.state.qd);
        (
            [h[0] - s * th[1].cos(), h[1] - s * th[1].sin()],
            [hv[0] + s * thd[1] * th[1].sin(), hv[1] - s * thd[1] * th[1].cos()],
        )
    };
    let l4 = pre.params.l[3];
    out.push(("SwingKnee -> stance leg".into(), body_point(pre, B::SwingKnee), on_stance_leg(post, l4)));
    out.push(("stance leg -> SwingKnee".into(), on_stance_leg(pre, l4), body_point(post, B::SwingKnee)));
    out
}

/// Runs a scenario and measures the invariants: `phases` are its inputs, each up to its end time
/// (the inputs change between two `advance` calls, as at a communication point; a run also ends at
/// a failure, a stuck integration or events that keep coming at one time).
pub fn run(name: &str, mut b: Biped, phases: &[(Ctl, f64)]) -> Report {
    let model = Model::new(&b.params);
    let mut r = Report {
        name: name.into(),
        entry_normal: f64::INFINITY,
        ke_gain: f64::NEG_INFINITY,
        end: "reached".into(),
        ..Default::default()
    };
    let sample = |b: &Biped, ctl: &Ctl, r: &mut Report| -> Sample {
        let (tau, d) = ctl(b.state.t, &b.state.q, &b.state.qd);
        let (e, k) = (b.energy(), kinetic(b));
        r.scale = r.scale.max(k + (e - k).abs());
        Sample { t: b.state.t, e, p: power(&tau, &d, &b.state.qd) }
    };
    let refs_of = |b: &Biped, old: Option<(ContactSet, [Option<f64>; 4], bool)>| -> [Option<f64>; 4] {
        let (x, xd) = world_state(b);
        let mut out = [None; 4];
        for cp in b.contact_set().points() {
            let src = match old {
                Some((_, _, true)) => swapped(cp),
                _ => cp,
            };
            out[cp as usize] = match old {
                Some((set, refs, _)) if set.contains(src) => refs[src as usize],
                _ => None,
            }
            .or(Some(point_kin(&b.params, &x, &xd, cp).pos[0]));
        }
        out
    };
    let check_contacts = |b: &Biped, refs: &[Option<f64>; 4], r: &mut Report| {
        let (x, xd) = world_state(b);
        let set = b.contact_set();
        for cp in set.points() {
            let k = point_kin(&b.params, &x, &xd, cp);
            let z = b.point_position(contact_body_point(cp))[1];
            r.height = r.height.max(k.pos[1].abs()).max(z.abs());
            r.speed = r.speed.max(k.vel[0].abs()).max(k.vel[1].abs());
            if let Some(y0) = refs[cp as usize] {
                r.drift = r.drift.max((k.pos[0] - y0).abs());
            }
        }
        let (pz, v) = contact_residual(&model, set, &x, &xd, b.state.knee == Knee::Locked);
        r.height = r.height.max(pz);
        r.speed = r.speed.max(v);
    };
    // the current impact-free span: its initial energy and the work of its closed segments; the
    // current segment (one mode) and its mode
    let mut e_ref = b.energy();
    let mut w_done = 0.0;
    let mut seg = vec![sample(&b, &phases[0].0, &mut r)];
    let mut seg_mode = mode_key(&b);
    let mut refs = refs_of(&b, None);
    let close = |seg: &[Sample], e_ref: f64, w_done: &mut f64, mode: ModeKey, r: &mut Report| {
        let cum = cumulative_work(seg);
        let st = r.modes.entry(mode).or_default();
        for k in 0..seg.len() {
            r.balance = r.balance.max((seg[k].e - e_ref - (*w_done + cum[k])).abs());
            st.balance = st.balance.max((seg[k].e - seg[0].e - cum[k]).abs());
        }
        *w_done += cum[seg.len() - 1];
    };
    let push = |seg: &mut Vec<Sample>, s: Sample| {
        if seg.last().is_some_and(|l| l.t >= s.t) {
            seg.pop();
        }
        seg.push(s);
    };
    r.weight = model.mtot * model.params.g0;
    let mut step = DT / 16.0;
    let mut stalls = 0;
    'phases: for (k, (ctl, t_end)) in phases.iter().enumerate() {
        if k > 0 {
            // new inputs: the span goes on, a new quadrature segment begins
            close(&seg, e_ref, &mut w_done, seg_mode, &mut r);
            seg = vec![sample(&b, ctl, &mut r)];
        }
        // the set is entered as it is unless a point pulls (then the next call's mode entry lifts
        // it, an event measured below)
        let (tau, d) = ctl(b.state.t, &b.state.q, &b.state.qd);
        let f = b.contact_forces(&tau, &d);
        let n = b.contact_set().points().iter().map(|&cp| f.point[cp as usize][1]).fold(f64::INFINITY, f64::min);
        if n >= -1e-9 * r.weight {
            r.entry_normal = r.entry_normal.min(n);
        }
        let mut input = |t: f64, q: &[f64; 6], qd: &[f64; 6]| ctl(t, q, qd);
        while b.state.t < *t_end {
            let prev = b.clone();
            let target = (b.state.t + step).min(*t_end);
            let res = b.advance_to_event(target, &mut input);
            let evs = b.drain_events();
            r.events.extend(evs.iter().map(|e| (e.t, e.kind)));
            r.modes.entry(seg_mode).or_default().time += b.state.t - prev.state.t;
            if res == Ok(AdvanceToEvent::Reached) {
                let s = sample(&b, ctl, &mut r);
                push(&mut seg, s);
                check_contacts(&b, &refs, &mut r);
                step = (2.0 * step).min(DT);
                stalls = 0;
                continue;
            }
            let failed = res.is_err();
            if !evs.is_empty() {
                let te = b.state.t;
                stalls = if te == prev.state.t { stalls + 1 } else { 0 };
                let impact = evs.iter().any(|e| {
                    matches!(
                        e.kind,
                        EventKind::Touchdown
                            | EventKind::GroundCollision
                            | EventKind::HeelContact
                            | EventKind::KneeStrike
                    )
                });
                let relabels =
                    evs.iter().filter(|e| matches!(e.kind, EventKind::LegSwap | EventKind::GroundCollision)).count();
                let legswap = evs.iter().any(|e| e.kind == EventKind::LegSwap);
                if impact || legswap {
                    let pre = pre_event(&prev, te, ctl);
                    if impact {
                        r.impacts += 1;
                        r.ke_gain = r.ke_gain.max(kinetic(&b) - kinetic(&pre));
                    } else {
                        assert_eq!(relabels, 1, "{name}: {evs:?}");
                        r.swaps += 1;
                        for (what, (p0, v0), (p1, v1)) in swap_pairs(&pre, &b) {
                            let dp = (p1[0] - p0[0]).abs().max((p1[1] - p0[1]).abs());
                            let dv = (v1[0] - v0[0]).abs().max((v1[1] - v0[1]).abs());
                            assert!(dp.is_finite() && dv.is_finite(), "{what}");
                            r.swap_pos = r.swap_pos.max(dp);
                            r.swap_vel = r.swap_vel.max(dv);
                            r.swap_speed = r.swap_speed.max(v0[0].hypot(v0[1]));
                        }
                    }
                    // a new impact-free span from the state after the event
                    close(&seg, e_ref, &mut w_done, seg_mode, &mut r);
                    e_ref = b.energy();
                    w_done = 0.0;
                    seg = vec![sample(&b, ctl, &mut r)];
                } else if !failed {
                    // no velocity jump, no relabelling: the span goes on, a new segment begins
                    let s = sample(&b, ctl, &mut r);
                    push(&mut seg, s);
                    close(&seg, e_ref, &mut w_done, seg_mode, &mut r);
                    seg = vec![s];
                }
                seg_mode = mode_key(&b);
                if !failed {
                    refs = refs_of(&b, Some((prev.contact_set(), refs, relabels % 2 == 1)));
                    check_contacts(&b, &refs, &mut r);
                    let (tau, d) = ctl(te, &b.state.q, &b.state.qd);
                    let f = b.contact_forces(&tau, &d);
                    for cp in b.contact_set().points() {
                        r.entry_normal = r.entry_normal.min(f.point[cp as usize][1]);
                    }
                }
                step = DT / 16.0;
            }
            match res {
                Ok(AdvanceToEvent::Stuck { t, reason }) => {
                    r.end = format!("stuck at {t}: {reason:?}");
                    break 'phases;
                }
                Err(f) => {
                    r.end = format!("{f:?} at {:.6}", b.state.t);
                    break 'phases; // the segment ends at its last sample (the failure state is not sampled)
                }
                _ => {}
            }
            if stalls > 20 {
                r.end = format!("no progress at {}: events keep coming", b.state.t);
                break 'phases;
            }
        }
    }
    close(&seg, e_ref, &mut w_done, seg_mode, &mut r);
    r
}
