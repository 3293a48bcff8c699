//! Tests of the `biped` command line through the biped FMUs: the closed loop, the plant alone,
//! CSV and plots, errors, the limit cycle, a closed stdout.
//!
//! The FMUs are built once per test run with `cargo xtask fmu` from the
//! workspace root (into `target/fmu`); set
//! `BIPED_FMU_DIR` to use FMUs built elsewhere instead. Without cargo the
//! tests are skipped with a message.

use analysis::built_fmus::fmu;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn plant() -> Option<PathBuf> {
    fmu("biped_plant")
}

fn controller() -> Option<PathBuf> {
    fmu("biped_controller")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("biped-cosim-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs `biped` with `args`; returns (exit status success, stdout, stderr).
fn biped(args: &[&str], cwd: Option<&Path>) -> (bool, String, String) {
    let mut c = Command::new(env!("CARGO_BIN_EXE_biped"));
    c.args(args);
    if let Some(d) = cwd {
        c.current_dir(d);
    }
    let o = c.output().expect("run biped");
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn simulate_json(extra: &[&str]) -> Value {
    let mut args = vec!["simulate", "--json"];
    args.extend_from_slice(extra);
    let (ok, out, err) = biped(&args, None);
    assert!(ok, "biped {args:?} failed: {err}");
    let lines: Vec<&str> = out.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "--json must print one line, got {out:?}");
    serde_json::from_str(lines[0]).unwrap_or_else(|e| panic!("not JSON ({e}): {out}"))
}

fn numbers(v: &Value) -> Vec<f64> {
    v.as_array().expect("array").iter().map(|x| x.as_f64().expect("number")).collect()
}

#[test]
fn closed_loop_walks_ten_seconds() {
    let (Some(p), Some(c)) = (plant(), controller()) else { return };
    // the default gait, upright: a step every 0.79 s, 0.68 m long
    let v = simulate_json(&["--stop", "10", "--plant", p.to_str().unwrap(), "--controller", c.to_str().unwrap()]);
    assert_eq!(v["fallen"], Value::Bool(false), "{v}");
    assert_eq!(v["failure"].as_i64(), Some(0), "{v}");
    let steps = v["steps"].as_i64().expect("steps is an integer");
    assert!(steps >= 11, "only {steps} steps: {v}");
    let times = numbers(&v["step_times"]);
    let lengths = numbers(&v["step_lengths"]);
    assert_eq!(times.len() as i64, steps);
    assert_eq!(lengths.len() as i64, steps);
    let diffs: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
    let period = diffs.iter().sum::<f64>() / diffs.len() as f64;
    assert!((0.75..=0.85).contains(&period), "mean step period {period} s: {v}");
    assert!((v["period_mean"].as_f64().unwrap() - period).abs() < 1e-12);
    for l in &lengths {
        assert!((0.63..=0.73).contains(l), "step length {l} m: {v}");
    }
    assert!((v["t_end"].as_f64().unwrap() - 10.0).abs() < 1e-9);
    assert!(v["mean_speed"].as_f64().unwrap() > 0.2, "{v}");
    // Connected by name: the torques one way, the joint states the other.
    let conns = v["connections"].as_array().unwrap();
    let has = |from: &str, name: &str| conns.iter().any(|c| c["from"] == from && c["name"] == name);
    for i in 1..=6 {
        assert!(has("plant", &format!("q[{i}]")) && has("plant", &format!("qd[{i}]")), "{conns:?}");
    }
    assert!(has("controller", "tau[2]"), "{conns:?}");
}

#[test]
fn plant_alone_falls_and_that_is_a_result() {
    let Some(p) = plant() else { return };
    let v = simulate_json(&["--stop", "10", "--plant", p.to_str().unwrap(), "--controller", "none"]);
    assert_eq!(v["fallen"], Value::Bool(true), "{v}");
    assert_ne!(v["failure"].as_i64(), Some(0), "{v}");
    let t_end = v["t_end"].as_f64().unwrap();
    assert!(t_end > 0.0 && t_end < 10.0, "{v}");
    assert!(v["failure_reason"].as_str().is_some_and(|s| !s.is_empty()), "{v}");
    assert_eq!(v["connections"].as_array().unwrap().len(), 0);
}

#[test]
fn csv_has_a_header_and_one_row_per_communication_point() {
    let Some(p) = plant() else { return };
    let c = controller();
    let d = tmp("csv");
    let csv = d.join("run.csv");
    let cpath = c.as_ref().map_or("none".to_string(), |c| c.to_str().unwrap().to_string());
    let v = simulate_json(&[
        "--stop",
        "0.5",
        "--plant",
        p.to_str().unwrap(),
        "--controller",
        &cpath,
        "--out",
        csv.to_str().unwrap(),
    ]);
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header[0], "time");
    for n in [
        "q[1]",
        "qd[6]",
        "phase",
        "step",
        "fallen",
        "failure",
        "hip_y",
        "t_collision",
        "step_length",
        "qc[3]",
        "qdc[6]",
    ] {
        assert!(header.contains(&n), "{n} not in {header:?}");
    }
    if c.is_some() {
        assert!(header.contains(&"tau[2]"), "controller outputs missing: {header:?}");
    }
    let rows: Vec<&str> = lines.collect();
    let n = v["communication_steps"].as_u64().unwrap() as usize;
    assert_eq!(rows.len(), n + 1, "one row per communication point, including t = 0 and the end");
    if c.is_some() {
        assert_eq!(n, 500);
    }
    for r in &rows {
        assert_eq!(r.split(',').count(), header.len());
    }
    let first: Vec<f64> = rows[0].split(',').map(|x| x.parse().unwrap()).collect();
    assert_eq!(first[0], 0.0);
    let last: f64 = rows[rows.len() - 1].split(',').next().unwrap().parse().unwrap();
    assert!((last - v["t_end"].as_f64().unwrap()).abs() < 1e-12);
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn plots_are_written() {
    let Some(p) = plant() else { return };
    let c = controller();
    let d = tmp("plot");
    let cpath = c.as_ref().map_or("none".to_string(), |c| c.to_str().unwrap().to_string());
    let stop = if c.is_some() { "2.5" } else { "1" };
    let (ok, _, err) = biped(
        &[
            "simulate",
            "--stop",
            stop,
            "--plant",
            p.to_str().unwrap(),
            "--controller",
            &cpath,
            "--plot",
            d.to_str().unwrap(),
        ],
        None,
    );
    assert!(ok, "{err}");
    for f in ["joints.svg", "phase_planes.svg", "stick.svg"] {
        let s = std::fs::read_to_string(d.join(f)).unwrap();
        assert!(s.starts_with("<svg") && s.contains("<polyline"), "{f}: not an SVG with lines");
    }
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn missing_default_controller_is_a_clear_error() {
    let d = tmp("nocontroller");
    let (ok, _, err) = biped(&["simulate", "--plant", "nonexistent.fmu"], Some(&d));
    assert!(!ok);
    assert!(err.contains("nonexistent.fmu"), "{err}");
    if let Some(p) = plant() {
        let (ok, _, err) = biped(&["simulate", "--plant", p.to_str().unwrap()], Some(&d));
        assert!(!ok);
        assert!(err.contains("--controller none"), "{err}");
    }
    let (ok, _, err) = biped(&["simulate", "--set", "q0[1]"], Some(&d));
    assert!(!ok && err.contains("NAME=VALUE"), "{err}");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn limit_cycle_through_the_fmus_is_stable() {
    let (Some(p), Some(c)) = (plant(), controller()) else { return };
    let (ok, out, err) = biped(
        &[
            "limit-cycle",
            "--slope",
            "3",
            "--gait",
            "lean-back",
            "--json",
            "--plant",
            p.to_str().unwrap(),
            "--controller",
            c.to_str().unwrap(),
        ],
        None,
    );
    assert!(ok, "{err}");
    let v: Value = serde_json::from_str(out.trim()).unwrap_or_else(|e| panic!("not JSON ({e}): {out}"));
    let x = numbers(&v["fixed_point"]);
    assert_eq!(x.len(), 12);
    // Near the notes' fixed point.
    for (a, b) in x.iter().zip(plant::WALKING_GAIT_X0) {
        assert!((a - b).abs() < 0.02, "{x:?}");
    }
    let period = v["period"].as_f64().unwrap();
    assert!((1.0..=1.25).contains(&period), "{v}");
    assert!((0.38..=0.48).contains(&v["step_length"].as_f64().unwrap()), "{v}");
    let eig = v["eigenvalues"].as_array().unwrap();
    assert!(!eig.is_empty() && eig.iter().all(|e| e.as_array().is_some_and(|p| p.len() == 2)), "{v}");
    let m = v["max_abs_eigenvalue"].as_f64().unwrap();
    assert!(m > 0.0 && m < 1.0, "not stable: {v}");
    assert_eq!(v["slope_deg"].as_f64(), Some(3.0));
    // issue 14's fields: the first gait walks on its toe, torso back, millimetres of clearance
    assert_eq!(v["gait"].as_str(), Some("lean-back"));
    assert_eq!(v["flat_foot_fraction"].as_f64(), Some(0.0), "{v}");
    let clearance = v["min_clearance"].as_f64().unwrap();
    assert!((0.0..0.01).contains(&clearance), "{v}");
    assert!((100.0..106.0).contains(&v["torso_mean_deg"].as_f64().unwrap()), "{v}");
}

#[test]
fn the_upright_gait_meets_its_targets_through_the_fmus() {
    let (Some(p), Some(c)) = (plant(), controller()) else { return };
    let (ok, out, err) = biped(
        &[
            "limit-cycle",
            "--slope",
            "3",
            "--gait",
            "upright",
            "--json",
            "--plant",
            p.to_str().unwrap(),
            "--controller",
            c.to_str().unwrap(),
        ],
        None,
    );
    assert!(ok, "{err}");
    let v: Value = serde_json::from_str(out.trim()).unwrap_or_else(|e| panic!("not JSON ({e}): {out}"));
    assert_eq!(v["gait"].as_str(), Some("upright"));
    // issue 14's targets, measured through the FMUs (1 ms zero-order hold)
    assert!(v["flat_foot_fraction"].as_f64().unwrap() >= 0.30, "{v}");
    assert!(v["min_clearance"].as_f64().unwrap() >= 0.02, "{v}");
    let torso = v["torso_mean_deg"].as_f64().unwrap();
    assert!((75.0..=90.0).contains(&torso), "{v}");
    assert!(v["max_abs_eigenvalue"].as_f64().unwrap() <= 0.7, "{v}");
    assert_eq!(v["paper_event_order"].as_bool(), Some(true), "{v}");
    let peak = numbers(&v["peak_torque"]).into_iter().fold(0.0, f64::max);
    assert!(peak <= 150.0, "{v}");
    // the gait's own fixed point is where the search starts: it is one already
    let stored = controller::gaits::builtin("upright").unwrap().fixed_point;
    for (a, b) in numbers(&v["fixed_point"]).iter().zip(stored) {
        assert!((a - b).abs() < 0.02, "{v}");
    }
}

/// Issue 14 item 3: with the gravity compensation set to the plant's slope, the default gait walks
/// 50 steps on every slope from 0 to 6 degrees in 0.5 degree steps, started from the 3 degree cycle;
/// without its slope schedule it scuffs on 0 degrees.
#[test]
fn the_default_gait_walks_every_slope_from_0_to_6_degrees() {
    let (Some(p), Some(c)) = (plant(), controller()) else { return };
    let walk = |deg: f64, extra: &[&str]| {
        let phi = deg.to_radians().to_string();
        let (sp, sc) = (format!("phi={phi}"), format!("phi={phi}"));
        let mut args = vec!["--set", &sp, "--set-controller", &sc, "--stop", "60"];
        args.extend_from_slice(extra);
        args.extend_from_slice(&["--plant", p.to_str().unwrap(), "--controller", c.to_str().unwrap()]);
        let v = simulate_json(&args);
        (v["steps"].as_u64().unwrap(), v["fallen"].as_bool().unwrap(), v)
    };
    for i in 0..=12 {
        let deg = 0.5 * i as f64;
        let (steps, fallen, v) = walk(deg, &[]);
        assert!(!fallen && steps >= 50, "{deg} deg: {v}");
    }
    let off = ["--set-controller", "theta4d_slope=0", "--set-controller", "hip_b_slope=0"];
    let (steps, fallen, v) = walk(0.0, &off);
    assert!(fallen && steps < 5, "{v}");
    assert_eq!(v["failure"].as_i64(), Some(2), "a scuff: {v}");
}

#[test]
fn a_fall_at_a_communication_point_is_reported_not_an_error() {
    // the upright gait on 5 degrees slips at t = 1.513 s, the plant's own clock a rounding below
    // the master's communication point 1.5130000000000001: a reported fall, not an fmi2Error
    let (Some(p), Some(c)) = (plant(), controller()) else { return };
    let phi = 5f64.to_radians().to_string();
    let v = simulate_json(&[
        "--gait",
        "upright",
        "--set",
        &format!("phi={phi}"),
        "--set-controller",
        &format!("phi={phi}"),
        "--stop",
        "3",
        "--plant",
        p.to_str().unwrap(),
        "--controller",
        c.to_str().unwrap(),
    ]);
    assert!(v["t_end"].as_f64().unwrap() > 1.0, "{v}");
    if v["failure"].as_i64() != Some(0) {
        assert!(v["failure_reason"].as_str().unwrap().contains("terminated"), "{v}");
    }
}

#[test]
fn an_unknown_gait_is_refused_with_the_list() {
    let (ok, _, err) = biped(&["simulate", "--gait", "moonwalk", "--stop", "0.1"], None);
    assert!(!ok);
    assert!(err.contains("moonwalk") && err.contains("upright") && err.contains("lean-back"), "{err}");
    let (ok, out, err) = biped(&["gait-design", "--list"], None);
    assert!(ok, "{err}");
    for g in controller::gaits::names() {
        assert!(out.contains(&format!("{g}: ")), "{out}");
    }
}

#[test]
fn gait_design_with_no_iterations_reproduces_a_stored_gait() {
    // the search's start is the stored gait's design; with no iterations it re-converges its
    // fixed point and writes the same parameters
    let d = tmp("gait-design");
    let out_file = d.join("again.json");
    let (ok, out, err) = biped(
        &[
            "gait-design",
            "--from",
            "upright",
            "--name",
            "again",
            "--max-iter",
            "0",
            "--json",
            "--out",
            out_file.to_str().unwrap(),
        ],
        None,
    );
    assert!(ok, "{err}");
    let v: Value = serde_json::from_str(out.trim()).unwrap_or_else(|e| panic!("not JSON ({e}): {out}"));
    assert_eq!(v["feasible"].as_bool(), Some(true), "{v}");
    assert_eq!(v["iterations"].as_u64(), Some(0));
    let g = controller::gaits::Gait::from_json(&std::fs::read_to_string(&out_file).unwrap()).unwrap();
    let stored = controller::gaits::builtin("upright").unwrap();
    assert_eq!(g.name, "again");
    assert_eq!(g.controller_params().unwrap(), stored.controller_params().unwrap());
    assert_eq!(g.plant_params().unwrap(), stored.plant_params().unwrap());
    for (a, b) in g.fixed_point.iter().zip(stored.fixed_point) {
        assert!((a - b).abs() < 1e-8, "{:?} vs {:?}", g.fixed_point, stored.fixed_point);
    }
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn a_closed_stdout_ends_biped_quietly() {
    // `biped ... | head`: the reader goes away before biped prints (the experiment takes a while).
    let mut child = Command::new(env!("CARGO_BIN_EXE_biped"))
        .args(["experiment", "disturbance", "--json"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run biped");
    drop(child.stdout.take());
    let o = child.wait_with_output().expect("wait for biped");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("panicked"), "biped panicked on a closed stdout: {err}");
    assert_eq!(o.status.code(), Some(141), "stderr: {err}");
}

/// The CSV of a run as its header and rows of numbers.
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(str::to_string).collect();
    let rows = lines.map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    (header, rows)
}

/// `simulate --start rest --set-controller law=3` with `extra`, its CSV in `dir`: the JSON summary,
/// the header and the rows.
fn simulate_from_rest(dir: &Path, extra: &[&str]) -> (Value, Vec<String>, Vec<Vec<f64>>) {
    simulate_from(dir, "rest", "law=3", extra)
}

/// `simulate --start START --set-controller LAW` with `extra`, its CSV in `dir`: the JSON summary,
/// the header and the rows.
fn simulate_from(dir: &Path, start: &str, law: &str, extra: &[&str]) -> (Value, Vec<String>, Vec<Vec<f64>>) {
    let (p, c) = (plant().unwrap(), controller().unwrap());
    let csv = dir.join(format!("{start}.csv"));
    let mut args = vec![
        "--start",
        start,
        "--set-controller",
        law,
        "--plant",
        p.to_str().unwrap(),
        "--controller",
        c.to_str().unwrap(),
        "--out",
        csv.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let v = simulate_json(&args);
    let (header, rows) = read_csv(&csv);
    (v, header, rows)
}

#[test]
fn start_rest_sets_the_zero_velocity_pose_and_the_hold_law_runs() {
    let (Some(_), Some(_)) = (plant(), controller()) else { return };
    let d = tmp("rest");
    let x0 = analysis::experiment::ZERO_VELOCITY_X0;
    // the lean-back gait's ankle spring (K0 = -35, KM = 50) sets the feedforward below
    let (_, header, rows) = simulate_from_rest(&d, &["--stop", "0.01", "--gait", "lean-back"]);
    let col = |n: &str| header.iter().position(|h| h == n).unwrap_or_else(|| panic!("{n} not in {header:?}"));
    let first = &rows[0];
    assert_eq!(first[col("time")], 0.0);
    for i in 0..6 {
        assert_eq!(first[col(&format!("q[{}]", i + 1))], x0[i], "q[{}]", i + 1);
        assert_eq!(first[col(&format!("qd[{}]", i + 1))], 0.0, "qd[{}]", i + 1);
    }
    // the hold law: mode 3, the feedforward of both flat feet (mid-sole centres of pressure)
    assert_eq!(first[col("mode")], 3.0);
    assert_eq!(first[col("hold_support")], 1.0);
    assert!((first[col("tau_ff[2]")] + 19.2589).abs() < 1e-3, "{}", first[col("tau_ff[2]")]);
    assert_eq!(first[col("tau[2]")], first[col("tau_ff[2]")]);
    // --set q0[i] changes single values of the rest pose
    let (_, header, rows) = simulate_from_rest(&d, &["--stop", "0.01", "--set", "q0[3]=-0.5"]);
    let col = |n: &str| header.iter().position(|h| h == n).unwrap();
    assert_eq!(rows[0][col("q[3]")], -0.5);
    assert_eq!(rows[0][col("q[2]")], x0[1]);
    // the default is the default gait's cycle
    let csv = d.join("cycle.csv");
    let (p, c) = (plant().unwrap(), controller().unwrap());
    let plant_args = ["--plant", p.to_str().unwrap(), "--controller", c.to_str().unwrap()];
    simulate_json(&[&plant_args[..], &["--stop", "0.01", "--out", csv.to_str().unwrap()]].concat());
    let (header, rows) = read_csv(&csv);
    let upright = controller::gaits::builtin("upright").unwrap();
    assert_eq!(rows[0][header.iter().position(|h| h == "q[2]").unwrap()], upright.fixed_point[1]);
    let (ok, _, err) = biped(&[&["simulate", "--start", "sitting"], &plant_args[..]].concat(), None);
    assert!(!ok && err.contains("rest") && err.contains("cycle"), "{err}");
    std::fs::remove_dir_all(&d).ok();
}

/// Section 4.2 through the FMUs: from rest with the rear foot as the stance foot (`--start
/// rest-rear`) the hybrid controller's start mode (mode 4) keeps the plant in double support with
/// every normal force pushing and within the friction cone, by the plant's own outputs, then the
/// legs swap and the robot walks (the default gait, upright).
#[test]
fn from_rest_rear_the_start_mode_walks_through_the_fmus() {
    let (Some(_), Some(_)) = (plant(), controller()) else { return };
    let d = tmp("rest-rear");
    let (v, header, rows) = simulate_from(&d, "rest-rear", "law=2", &["--stop", "3"]);
    assert_eq!(v["fallen"], Value::Bool(false), "{v}");
    // three landings in 3 s; the lift-off (the legs' swap, the plant's first `step`) is no step
    assert!(v["steps"].as_i64().unwrap() >= 3, "{v}");
    let swaps = numbers(&v["swaps_without_step"]);
    assert_eq!(swaps.len(), 1, "{v}");
    assert_eq!(numbers(&v["step_times"]).len() as i64, v["steps"].as_i64().unwrap(), "{v}");
    let col = |n: &str| header.iter().position(|h| h == n).unwrap_or_else(|| panic!("{n} not in {header:?}"));
    let x0 = analysis::experiment::zero_velocity_rear_stance();
    for i in 0..6 {
        assert_eq!(rows[0][col(&format!("q[{}]", i + 1))], x0[i]);
    }
    let start: Vec<&Vec<f64>> = rows.iter().take_while(|r| r[col("mode")] == 4.0).collect();
    assert!(start.len() > 400 && start.len() < 500, "{} points in the start mode", start.len());
    let mu = plant::Params::default().mu;
    let mut heel_up = false;
    for r in &start[1..start.len() - 1] {
        let t = r[col("time")];
        assert_eq!(r[col("step")], 0.0, "t = {t}");
        assert_eq!(r[col("phase")], 4.0, "t = {t}");
        // the front foot flat; the rear (stance) foot flat, then on its toe from the heel's lift-off on
        assert_eq!(r[col("contact[2]")], 3.0, "t = {t}");
        let rear = r[col("contact[1]")];
        let allowed = if heel_up { rear == 2.0 } else { rear == 2.0 || rear == 3.0 };
        assert!(allowed, "t = {t}: rear foot {rear}");
        heel_up |= rear == 2.0;
        for f in 1..=2 {
            let (n, tang) = (r[col(&format!("fn[{f}]"))], r[col(&format!("ft[{f}]"))]);
            assert!(n > 5.0 && tang.abs() < 0.3 * mu * n, "t = {t}, foot {f}: fn {n} N, ft {tang} N");
        }
    }
    assert!(heel_up && start[10][col("contact[1]")] == 2.0, "the rear heel lifts within 10 ms");
    // after the hand-over the first step, on the walking law
    let after = &rows[start.len()];
    assert_eq!((after[col("step")], after[col("mode")]), (1.0, 1.0));
    let t_swap = swaps[0];
    // (within the last communication step of the start mode's rows)
    let last_start = start[start.len() - 1][col("time")];
    assert!(t_swap > last_start - 1e-3 && t_swap <= after[col("time")], "swap at {t_swap}, start to {last_start}");
    // the plant's record of the swap (t_collision, qc), as at a ground collision
    assert_eq!(after[col("t_collision")], t_swap);
    assert!(after[col("step_length")] > 0.1, "the front foot is the new stance foot: {}", after[col("step_length")]);
    std::fs::remove_dir_all(&d).ok();
}

/// Standing 10 s from the section 4.2 pose with the hold law: no event, both feet flat all the
/// time, the normal forces carrying the weight.
#[test]
fn stands_ten_seconds_from_rest_with_the_hold_law() {
    let (Some(_), Some(_)) = (plant(), controller()) else { return };
    let d = tmp("stand");
    let x0 = analysis::experiment::ZERO_VELOCITY_X0;
    let (v, header, rows) = simulate_from_rest(&d, &["--stop", "10"]);
    assert_eq!(v["fallen"], Value::Bool(false), "{v}");
    assert_eq!(v["failure"].as_i64(), Some(0), "{v}");
    assert_eq!(v["steps"].as_i64(), Some(0), "{v}");
    assert!((v["t_end"].as_f64().unwrap() - 10.0).abs() < 1e-9, "{v}");
    let col = |n: &str| header.iter().position(|h| h == n).unwrap_or_else(|| panic!("{n} not in {header:?}"));
    let p = plant::Params::walking_preset();
    let w = p.m.iter().sum::<f64>() * p.g0 * p.phi.cos();
    for r in &rows {
        let t = r[col("time")];
        assert_eq!(r[col("step")], 0.0, "t = {t}");
        assert_eq!(r[col("phase")], 4.0, "t = {t}: double support, the other knee locked");
        assert_eq!((r[col("contact[1]")], r[col("contact[2]")]), (3.0, 3.0), "t = {t}: both feet flat");
        let sum = r[col("fn[1]")] + r[col("fn[2]")];
        assert!((sum - w).abs() < 1e-6 * w, "t = {t}: normal forces {sum} N, m g cos(phi) = {w} N");
        for i in 0..6 {
            assert!((r[col(&format!("q[{}]", i + 1))] - x0[i]).abs() < 1e-6, "t = {t}: q[{}] moved", i + 1);
        }
    }
    std::fs::remove_dir_all(&d).ok();
}

/// The third-party PD controller FMU of `tests/c/third_party_pd` (only the connections `q`, `qd` in,
/// `tau` out, and its own gains), built into `dir` with gcc as `tests/c/run.sh` does; `None` (the
/// caller skips) without gcc or python3.
fn third_party_pd(dir: &Path) -> Option<PathBuf> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/c/third_party_pd");
    let xml = std::fs::read_to_string(src.join("modelDescription.xml")).unwrap();
    let guid = xml.split("guid=\"").nth(1).and_then(|s| s.split('"').next()).expect("guid");
    let fmu = dir.join("fmu");
    std::fs::create_dir_all(fmu.join("binaries/linux64")).unwrap();
    std::fs::copy(src.join("modelDescription.xml"), fmu.join("modelDescription.xml")).unwrap();
    let gcc = Command::new("gcc")
        .args(["-std=c11", "-O2", "-shared", "-fPIC", &format!("-DPD_GUID=\"{guid}\"")])
        .arg(src.join("third_party_pd.c"))
        .args(["-o", "binaries/linux64/third_party_pd.so", "-lm"])
        .current_dir(&fmu)
        .status();
    let zip = |_| {
        Command::new("python3")
            .args(["-m", "zipfile", "-c", "../third_party_pd.fmu", "modelDescription.xml", "binaries"])
            .current_dir(&fmu)
            .status()
    };
    match gcc.and_then(|s| if s.success() { zip(()) } else { Ok(s) }) {
        Ok(s) if s.success() => Some(dir.join("third_party_pd.fmu")),
        r => {
            eprintln!("SKIPPED: cannot build the third-party PD FMU with gcc and python3 ({r:?})");
            None
        }
    }
}

/// Every command that takes `--controller` runs with a controller FMU that has only the
/// connections: the gait's controller values are not sent to it, and a command's own controller
/// value that it has no variable for (`limit-cycle --slope`'s `phi`) is noted on stderr.
#[test]
fn every_command_with_a_controller_runs_a_third_party_one() {
    let Some(p) = plant() else { return };
    let d = tmp("third-party");
    let Some(pd) = third_party_pd(&d) else { return };
    let (p, pd) = (p.to_str().unwrap(), pd.to_str().unwrap());
    // the third-party PD is tuned for the lean-back gait (its plant values and fixed point)
    let lean = ["--gait", "lean-back"];
    let (ok, out, err) =
        biped(&[&["simulate", "--json", "--stop", "3", "--plant", p, "--controller", pd], &lean[..]].concat(), None);
    assert!(ok, "{err}");
    let v: Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!((v["fallen"].as_bool(), v["steps"].as_u64()), (Some(false), Some(2)), "{v}");
    assert!(!err.contains("note:"), "simulate sets no controller value of its own: {err}");
    let (ok, out, err) = biped(
        &[&["limit-cycle", "--slope", "3", "--json", "--plant", p, "--controller", pd], &lean[..]].concat(),
        None,
    );
    assert!(ok, "{err}");
    assert!(
        err.contains("(third_party_pd) has no variable \"phi\": phi = 0.0523") && err.contains("not set there"),
        "{err}"
    );
    let v: Value = serde_json::from_str(out.trim()).unwrap_or_else(|e| panic!("not JSON ({e}): {out}"));
    let m = v["max_abs_eigenvalue"].as_f64().unwrap();
    assert!(m > 0.0 && m < 1.0, "the PD's cycle, as ours without compensation, is stable: {v}");
    for (a, b) in numbers(&v["fixed_point"]).iter().zip(plant::WALKING_GAIT_X0) {
        assert!((a - b).abs() < 0.02, "{v}");
    }
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn a_tiny_sweep_writes_its_table_and_prints_the_summary() {
    let d = tmp("sweep");
    let spec = d.join("tiny.toml");
    std::fs::write(
        &spec,
        "[run]\nengine = \"in-process\"\nlaw = \"pd\"\nsteps = 2\n\n[[vary]]\nname = \"plant.qd0[2]\"\noffset = [-1.5, 0.0]\npoints = 2\n\n[[vary]]\nname = \"controller.Kp4\"\nvalues = [150.0]\n",
    )
    .unwrap();
    let out = d.join("out");
    let (ok, stdout, err) = biped(
        &["sweep", spec.to_str().unwrap(), "--json", "--quiet", "--threads", "2", "--out", out.to_str().unwrap()],
        None,
    );
    assert!(ok, "{err}");
    let v: Value = serde_json::from_str(stdout.trim()).unwrap_or_else(|e| panic!("not JSON ({e}): {stdout}"));
    assert_eq!(v["runs"], 2);
    assert_eq!(v["converged"].as_u64().unwrap() + v["fell"].as_u64().unwrap(), 2, "{v}");
    assert_eq!(v["fell"], 1, "{v}");
    assert_eq!((v["walking"].as_u64(), v["error"].as_u64(), v["threads"].as_u64()), (Some(0), Some(0), Some(2)));
    assert!(v["wall_time_s"].as_f64().unwrap() > 0.0 && v["runs_per_second"].as_f64().unwrap() > 0.0);
    let table = std::fs::read_to_string(v["table"].as_str().unwrap()).unwrap();
    let mut lines = table.lines();
    assert_eq!(
        lines.next().unwrap(),
        "run,plant.qd0[2],controller.Kp4,outcome,steps,steps_to_converge,t_end,failure,peak_friction_ratio,peak_torque"
    );
    assert!(lines.next().unwrap().contains(",150,fell,"), "{table}");
    assert!(lines.next().unwrap().contains(",150,converged,2,"), "{table}");
    for p in v["plots"].as_array().unwrap() {
        assert!(Path::new(p.as_str().unwrap()).exists(), "{p}");
    }
    assert!(out.join("fractions_plant.qd0_2.png").exists());
}

#[test]
fn a_bad_sweep_spec_is_refused_naming_the_line() {
    let d = tmp("sweep-bad");
    let spec = d.join("bad.toml");
    std::fs::write(&spec, "[run]\nengine = \"in-process\"\nlaw = \"pd\"\nsteps = 2\n\n[[vary]]\nname = \"plant.mass[3]\"\nvalues = [1.0]\n").unwrap();
    let (ok, stdout, err) = biped(&["sweep", spec.to_str().unwrap(), "--out", d.join("out").to_str().unwrap()], None);
    assert!(!ok && stdout.is_empty(), "{stdout}");
    assert!(err.contains("bad.toml: line 7: plant.mass[3]"), "{err}");
    assert!(!d.join("out").exists());
}

#[test]
fn a_sweeps_chunks_are_its_tables_rows_and_its_plots_can_be_drawn_from_the_table() {
    let d = tmp("sweep-chunks");
    let spec = d.join("grid.toml");
    std::fs::write(
        &spec,
        "[run]\nengine = \"in-process\"\nlaw = \"pd\"\nsteps = 2\n\n[[vary]]\nname = \"plant.qd0[2]\"\noffset = [-1.5, 0.0]\npoints = 3\n\n[[vary]]\nname = \"plant.phi\"\nvalues = [0.0, 0.01]\n",
    )
    .unwrap();
    let s = spec.to_str().unwrap();
    let sweep = |out: &Path, extra: &[&str]| {
        let mut args = vec!["sweep", s, "--quiet", "--json", "--threads", "1", "--out", out.to_str().unwrap()];
        args.extend_from_slice(extra);
        let (ok, stdout, err) = biped(&args, None);
        assert!(ok, "{err}");
        let v: Value = serde_json::from_str(stdout.trim()).unwrap_or_else(|e| panic!("not JSON ({e}): {stdout}"));
        v
    };
    let (ok, stdout, err) = biped(&["sweep", s, "--check", "--json"], None);
    assert!(ok, "{err}");
    assert_eq!(serde_json::from_str::<Value>(stdout.trim()).unwrap()["runs"], 6);
    let whole = sweep(&d.join("whole"), &[]);
    let table = std::fs::read_to_string(d.join("whole/table.csv")).unwrap();
    // chunks 0..4 and 4..6: the same header, the rows of the whole table
    let mut joined = String::new();
    for (k, runs) in ["0..4", "4..6"].into_iter().enumerate() {
        let out = d.join(format!("chunk{k}"));
        let v = sweep(&out, &["--runs", runs, "--no-plots"]);
        assert_eq!(v["plots"].as_array().unwrap().len(), 0, "{v}");
        let t = std::fs::read_to_string(out.join("table.csv")).unwrap();
        joined += if k == 0 { &t } else { t.split_once('\n').unwrap().1 };
    }
    assert_eq!(joined, table);
    // the plots of the assembled table are the whole sweep's
    std::fs::write(d.join("joined.csv"), &joined).unwrap();
    let drawn = sweep(&d.join("drawn"), &["--plots-from", d.join("joined.csv").to_str().unwrap()]);
    assert_eq!(
        (drawn["runs"].clone(), drawn["converged"].clone()),
        (whole["runs"].clone(), whole["converged"].clone())
    );
    assert_eq!(std::fs::read(d.join("drawn/basin.svg")).unwrap(), std::fs::read(d.join("whole/basin.svg")).unwrap());
    // a range past the end, and a table of another spec, are refused
    let (ok, _, err) = biped(&["sweep", s, "--runs", "4..7", "--out", d.join("x").to_str().unwrap()], None);
    assert!(!ok && err.contains("4..7"), "{err}");
    std::fs::write(d.join("other.csv"), table.replace("plant.phi", "controller.phi")).unwrap();
    let (ok, _, err) = biped(&["sweep", s, "--plots-from", d.join("other.csv").to_str().unwrap()], None);
    assert!(!ok && err.contains("header"), "{err}");
    std::fs::remove_dir_all(&d).ok();
}
