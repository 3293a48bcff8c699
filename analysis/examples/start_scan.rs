//! Scratch scan of the start law's parameters (not kept).
use analysis::experiment::{zero_velocity_rear_stance, Setup, BUILTIN_GAINS};

fn main() {
    let gait = controller::gaits::builtin("upright").unwrap();
    let base = Setup::for_gait(BUILTIN_GAINS, &gait, None, 1e-3).unwrap();
    let x0 = zero_velocity_rear_stance();
    let none = |_t: f64| [0.0; 6];
    for push in [0.85, 0.88, 0.9, 0.92, 0.95] {
        for rise in [0.1, 0.15, 0.2] {
            for hold in [0.1, 0.15, 0.2, 0.25] {
                for unload in [0.06, 0.08, 0.1, 0.12, 0.15] {
                    for torso in [-0.1, 0.0, 0.1] {
                        for cop in [0.03, 0.05, 0.07] {
                            let mut s = base.clone();
                            let st = &mut s.hybrid.start;
                            (st.push, st.rise, st.hold, st.unload, st.torso, st.cop) =
                                (push, rise, hold, unload, torso, cop);
                            let (o, _) = s.run(true, &x0, &none, false).unwrap();
                            if o.converged {
                                let e: Vec<String> = o.step_errors.iter().map(|e| format!("{e:.3}")).collect();
                                println!(
                                    "{push} {rise} {hold} {unload} {torso} {cop} n={:?} e {}",
                                    o.steps_to_converge,
                                    e.join(" ")
                                );
                            }
                        }
                    }
                }
            }
        }
    }
}
