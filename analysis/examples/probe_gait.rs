//! Exploration: the notes' probe gait on this plant, with overrides `name=value`.
use analysis::design::measure_step;
use analysis::gait::{find_gait, gait_newton};
use analysis::inprocess::Law;
use controller::swing::SwingShaping;
use controller::ControllerParams;
use plant::Params;

fn main() {
    let mut plant = Params { k0: -30.99, km: 42.69, ..Params::walking_preset() };
    let mut ctrl = ControllerParams {
        torso_setpoint: 1.434,
        swing: SwingShaping {
            kp_hip: 440.7,
            kd_hip: 28.8,
            hip_h: 2.392,
            hip_c: 0.115,
            hip_b: 0.337,
            kp_knee: 143.4,
            kd_knee: 11.65,
            knee_flex: -0.681,
            knee_switch: 0.254,
            knee_switch_width: 0.0,
        },
        ..ControllerParams::default()
    };
    for a in std::env::args().skip(1) {
        let (k, v) = a.split_once('=').unwrap();
        let v: f64 = v.parse().unwrap();
        let s = &mut ctrl.swing;
        match k {
            "K0" => plant.k0 = v,
            "KM" => plant.km = v,
            "theta4d" => ctrl.torso_setpoint = v,
            "theta6d" => ctrl.theta6_setpoint = v,
            "kp_hip" => s.kp_hip = v,
            "kd_hip" => s.kd_hip = v,
            "hip_h" => s.hip_h = v,
            "hip_c" => s.hip_c = v,
            "hip_b" => s.hip_b = v,
            "kp_knee" => s.kp_knee = v,
            "kd_knee" => s.kd_knee = v,
            "knee_flex" => s.knee_flex = v,
            "knee_switch" => s.knee_switch = v,
            "w" => s.knee_switch_width = v,
            _ => panic!("{k}"),
        }
    }
    ctrl.model = plant.clone();
    let x0 = [3.13934, -1.24526, -0.50870, -3.94816, 0.0, 1.52580, 0.0, -1.23631, 0.59024, 0.26452, 0.0, -2.39813];
    let law = Law::new(ctrl.clone());
    match find_gait(&plant, &ctrl, x0, &gait_newton()) {
        Ok(lc) => {
            let m = measure_step(&plant, &law, &lc.fixed_point, 1e-10);
            println!(
                "T {:.3} L {:.3} eig {:.3} flat {:.3} clear {:.4} at {:.3} torso {:.1} tau {:.0?} ev {:?}",
                lc.period,
                lc.step_length,
                lc.max_abs_eigenvalue,
                m.flat_foot_fraction,
                m.min_clearance,
                m.t_min_clearance,
                m.torso_mean_deg,
                m.peak_torque,
                m.events
            );
        }
        Err(e) => {
            let m = measure_step(&plant, &law, &x0, 1e-10);
            println!("no cycle: {e}; from x0: {m:?}")
        }
    }
}
