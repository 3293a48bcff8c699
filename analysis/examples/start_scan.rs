//! The scan that chose the start mode's defaults (docs/results.md, section 6, item 4): the
//! zero-velocity experiment's hybrid run (upright, 1 ms hold, 10 steps) over a grid of the start
//! law's schedule and targets (`controller::start::StartParams`), one line per run that reaches the
//! cycle: the parameters, `steps_to_converge` and every `e_n`.
//!
//! `cargo run --release -p analysis --example start_scan` (2700 runs, about 8 minutes on one core).

use analysis::experiment::{zero_velocity_rear_stance, Setup, BUILTIN_GAINS};

fn main() -> Result<(), String> {
    let gait = controller::gaits::builtin("upright").map_err(|e| e.0)?;
    let base = Setup::for_gait(BUILTIN_GAINS, &gait, None, analysis::walking::DEFAULT_STEP)?;
    let x0 = zero_velocity_rear_stance();
    let none = |_t: f64| [0.0; 6];
    println!("push rise hold unload torso cop steps_to_converge e_1..e_n");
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
                            let (o, _) = s.run(true, &x0, &none, false)?;
                            if let (true, Some(n)) = (o.converged, o.steps_to_converge) {
                                let e: Vec<String> = o.step_errors.iter().map(|e| format!("{e:.3}")).collect();
                                println!("{push} {rise} {hold} {unload} {torso} {cop} {n} {}", e.join(" "));
                            }
                        }
                    }
                }
            }
        }
    }
    Ok(())
}
