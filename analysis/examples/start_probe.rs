//! Scratch probe of the start law (not kept).
use analysis::experiment::{Setup, ZERO_VELOCITY_X0, BUILTIN_GAINS};
use controller::hybrid::{HybridController, SupervisorState};
use controller::start::{StartLaw, StartParams};
use plant::{AdvanceToEvent, Biped, EventKind};

fn main() {
    let args: Vec<f64> = std::env::args().skip(1).map(|a| a.parse().unwrap()).collect();
    let verbose = std::env::var("V").is_ok();
    let gait = controller::gaits::builtin("upright").unwrap();
    let setup = Setup::for_gait(BUILTIN_GAINS, &gait, None, 1e-3).unwrap();
    let plant = setup.plant.clone();
    let ctrl = setup.controller.clone();
    let mut hyb = HybridController::new(ctrl.clone(), setup.hybrid, setup.gains.clone(), setup.cycle.clone());
    if let Ok(c) = std::env::var("C") { hyb.settings.c = c.parse().unwrap(); }
    let mut sup = SupervisorState::default();
    let mut sp = StartParams::default();
    if args.len() >= 3 { sp.duration = args[0]; sp.lift = args[1]; sp.torso = args[2]; }
    if args.len() >= 4 { sp.cop = args[3]; }
    if args.len() >= 8 { sp.push = args[4]; sp.t_push = args[5]; sp.t_hold = args[6]; sp.unload = args[7]; }
    let q0: [f64; 6] = std::array::from_fn(|i| ZERO_VELOCITY_X0[i]);
    let (q, qd) = plant::impact::relabel(&q0, &[0.0; 6]);
    let law = StartLaw::new(&ctrl, sp, &q);
    let mut b = Biped::new(plant, q, qd, 1e-9).unwrap();
    b.drain_events();
    let dt = 1e-3;
    let xs = setup.x_star;
    let mut t0 = 0.0;
    let thr: f64 = std::env::var("THR").map(|v| v.parse().unwrap()).unwrap_or(10.0);
    let pull: f64 = std::env::var("PULL").map(|v| v.parse().unwrap()).unwrap_or(5.0);
    for k in 0..12000 {
        let t = k as f64 * dt;
        let (q, qd) = (b.state.q, b.state.qd);
        let (tau, mode) = if b.state.step == 0 {
            let Some(out) = law.torques(t, &q, &qd) else { println!("no solution at {t}"); break };
            if law.rear_normal(t) < thr {
                let (qn, qdn) = plant::impact::relabel(&q, &qd);
                let (n, o) = hyb.update(&sup, t, &qn, &qdn, 1, 1);
                let o_tau = if std::env::var("PD1").is_ok() { hyb.walking.torques(&qn, &qdn, 1) } else { sup = n; o.tau };
                let o = controller::hybrid::HybridOutput { tau: o_tau, ..o };
                let tau = law.handover(&q, &qd, &o.tau, pull).unwrap();
                println!("handover at {t}: tau_new {:?} -> {:?}", o.tau, tau);
                let ei: Vec<String> = (0..12).map(|i| format!("{:.3}", if i < 6 { qn[i] - xs[i] } else { qdn[i-6] - xs[i] })).collect();
                println!("HANDOVER t {t:.3} q1 {:.3} d {:.3} dx {}", q[0], o.distance, ei.join(" "));
                (tau, 8)
            } else {
            (out.tau, 9)
            }
        } else if b.state.step == 1 && std::env::var("PD1").is_ok() {
            (hyb.walking.torques(&q, &qd, b.phase()), 1)
        } else {
            let (n, o) = hyb.update(&sup, t, &q, &qd, b.phase(), b.state.step as i32);
            sup = n;
            (o.tau, o.mode)
        };
        let f = b.contact_forces(&tau, &[0.0; 6]);
        if verbose && (k % 20 == 0 || (b.state.step == 0 && t > law.params.t_push + law.params.t_hold + law.params.unload - 0.03)) {
            let com = b.com_position();
            println!("t {t:.3} mode {mode} phase {} contact {:?} q1 {:.4} th3 {:.3} tau {:?} Nr {:.1} Ftr {:.1} Nf {:.1} Ftf {:.1} copf {:.3} com {:.3},{:.3} step {}",
                b.phase(), b.state.contact, q[0], q[0]+q[1]+q[2], tau.map(|v| (v*10.0).round()/10.0),
                f.foot[0][1], f.foot[0][0], f.foot[1][1], f.foot[1][0], f.cop[1], com[0], com[1], b.state.step);
        }
        let mut input = |_t: f64, _q: &[f64; 6], _qd: &[f64; 6]| (tau, [0.0; 6]);
        loop {
            let r = b.advance_to_event(t + dt, &mut input);
            for e in b.drain_events() { if verbose || matches!(e.kind, EventKind::GroundCollision | EventKind::LegSwap) { println!("  {:.4} {:?}: {}", e.t, e.kind, e.message); } }
            match r {
                Ok(AdvanceToEvent::Reached) => break,
                Ok(AdvanceToEvent::Event(EventKind::GroundCollision | EventKind::LegSwap)) => {
                    let x: Vec<f64> = b.state.q.iter().chain(b.state.qd.iter()).cloned().collect();
                    let e = (0..12).map(|i| (x[i] - xs[i]).abs()).fold(0.0, f64::max);
                    let ei: Vec<String> = (0..12).map(|i| format!("{:.3}", x[i] - xs[i])).collect();
                    println!("STEP {} at {:.4} (period {:.3}) e = {e:.4} switches {} dx {}", b.state.step, b.state.t, b.state.t - t0, sup.switches, ei.join(" "));
                    t0 = b.state.t;
                }
                Ok(AdvanceToEvent::Event(_)) => {}
                Ok(AdvanceToEvent::Stuck { t, reason }) => { println!("stuck {t} {reason:?}"); return; }
                Err(f) => { println!("failure {} at {:.4}", f.describe(), b.state.t); return; }
            }
        }
        if b.state.step >= 10 { break; }
    }
}
