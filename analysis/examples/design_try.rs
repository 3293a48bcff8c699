//! Exploration: the design search from the notes' probe.
use analysis::design::{search, Design, SearchOptions, Targets};
use controller::gaits::Gait;

fn main() {
    let base = Gait {
        name: "probe".into(),
        description: String::new(),
        slope: 3f64.to_radians(),
        plant: vec![("K0".into(), -30.99), ("KM".into(), 42.69)],
        controller: vec![
            ("theta4d".into(), 1.434),
            ("Kp_hip".into(), 440.7),
            ("Kd_hip".into(), 28.8),
            ("hip_h".into(), 2.392),
            ("hip_c".into(), 0.115),
            ("hip_b".into(), 0.337),
            ("Kp_knee".into(), 143.4),
            ("Kd_knee".into(), 11.65),
            ("knee_flex".into(), -0.681),
            ("knee_switch".into(), 0.254),
            ("knee_switch_width".into(), 0.02),
        ],
        fixed_point: [
            3.13934, -1.24526, -0.50870, -3.94816, 0.0, 1.52580, 0.0, -1.23631, 0.59024, 0.26452, 0.0, -2.39813,
        ],
        design: serde_json::Value::Null,
    };
    let d = Design::of(&base).unwrap();
    let r =
        search(&base, &d, &Targets::default(), &SearchOptions { verbose: true, max_iter: 100, ..Default::default() })
            .unwrap();
    println!("{}", serde_json::to_string_pretty(&serde_json::json!({
        "values": r.design.values, "feasible": r.feasible, "binding": r.binding, "evals": r.evaluations, "wall": r.wall_time_s,
        "fixed_point": r.best.cycle.fixed_point, "metrics": r.best.metrics, "eig": r.best.cycle.max_abs_eigenvalue})).unwrap());
}
