//! Sweeps that run: the outcome of known starts, the table the same bit for bit on 1 and 2
//! threads (grid and seeded random), a refused value as an error row among good ones, the FMU
//! engine with the project's controller and a third-party one, with eq. 28 on the plant's inputs,
//! and with its FMUs from the cache.

use std::path::{Path, PathBuf};

use sweep::classify::Outcome;
use sweep::Sweep;

fn sweep(text: &str) -> Sweep {
    Sweep::parse(text, Default::default()).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

const PD: &str = "[run]\nengine = \"in-process\"\nlaw = \"pd\"\n";

#[test]
fn the_fixed_point_converges_and_a_large_kick_falls() {
    let s = sweep(&format!(
        "{PD}steps = 4\n\n[[vary]]\nname = \"plant.qd0[2]\"\noffset = [-1.5, 0.0]\npoints = 2\n\n[classify]\nreference = \"fixed-point\"\n"
    ));
    let rows = s.execute(1, &|_| {});
    assert_eq!(rows[1].values, vec![s.engine.fixed_point()[7]]);
    let (a, b) = (&rows[1].result, &rows[0].result);
    assert_eq!((a.outcome, a.steps, a.steps_to_converge), (Outcome::Converged, 4, Some(1)), "{a:?}");
    assert_eq!(b.outcome, Outcome::Fell, "{b:?}");
    assert!(b.steps < 4 && !b.failure.is_empty() && b.t_end < a.t_end, "{b:?}");
}

/// The CSV, and the Parquet file's bytes.
fn table(s: &Sweep, threads: usize, dir: &Path) -> (String, Vec<u8>) {
    let rows = s.execute(threads, &|_| {});
    let summary = s.write(dir, &rows, 1.0, threads).unwrap();
    assert_eq!(summary.runs, s.runs());
    let parquet = summary.parquet.expect("a whole sweep's table is written as Parquet too");
    (std::fs::read_to_string(&summary.table).unwrap(), std::fs::read(parquet).unwrap())
}

#[test]
fn the_table_is_the_same_on_one_and_two_threads() {
    let dir = std::env::temp_dir().join(format!("sweep-threads-{}", std::process::id()));
    for text in [
        format!("{PD}steps = 2\n\n[[vary]]\nname = \"plant.qd0[2]\"\noffset = [-0.01, 0.01]\npoints = 3\n\n[[vary]]\nname = \"plant.q0[3]\"\noffset = [-0.01, 0.01]\npoints = 2\n"),
        format!("{PD}steps = 2\n\n[sampling]\nmethod = \"random\"\nruns = 6\nseed = 11\n\n[[vary]]\nname = \"plant.m[3]\"\nscale = [0.9, 1.1]\n\n[[vary]]\nname = \"controller.Kp4\"\nvalues = [140.0, 150.0, 160.0]\n"),
    ] {
        let s = sweep(&text);
        let (one, one_parquet) = table(&s, 1, &dir.join("one"));
        let (two, two_parquet) = table(&s, 2, &dir.join("two"));
        assert_eq!(one, two);
        assert!(one_parquet == two_parquet, "the Parquet tables differ");
        assert_eq!(one.lines().count(), s.runs() + 1);
        assert!(one.starts_with("run,plant."), "{one}");
        assert!(one.lines().next().unwrap().ends_with(",outcome,steps,steps_to_converge,t_end,failure,peak_friction_ratio,peak_torque"));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_refused_value_is_an_error_row_and_the_sweep_goes_on() {
    let s = sweep(&format!("{PD}steps = 1\n\n[[vary]]\nname = \"plant.m[3]\"\nvalues = [-1.0, 8.0]\n"));
    let rows = s.execute(2, &|_| {});
    assert_eq!(rows[0].result.outcome, Outcome::Error);
    assert!(rows[0].result.failure.contains("m[3]"), "{:?}", rows[0].result);
    assert_ne!(rows[1].result.outcome, Outcome::Error, "{:?}", rows[1].result);
}

#[test]
fn the_plant_masses_change_the_plant_not_the_controllers_model() {
    // a heavier torso with the hybrid controller's nominal model walks differently from one the
    // controller knows about (PD + gravity compensation on the gait's own slope uses no model)
    let hybrid = "[run]\nengine = \"in-process\"\nlaw = \"hybrid\"\n";
    let s = sweep(&format!(
        "{hybrid}steps = 3\n\n[[vary]]\nname = \"plant.m[3]\"\nscale = [1.2, 1.2]\npoints = 1\nalso = [\"controller.m[3]\"]\n\n[[vary]]\nname = \"plant.I[3]\"\nvalues = [2.0]\n"
    ));
    let t = s.execute(1, &|_| {});
    let only_plant = sweep(&format!("{hybrid}steps = 3\n\n[[vary]]\nname = \"plant.m[3]\"\nscale = [1.2, 1.2]\npoints = 1\n\n[[vary]]\nname = \"plant.I[3]\"\nvalues = [2.0]\n"));
    let u = only_plant.execute(1, &|_| {});
    assert_eq!(
        s.columns().iter().map(|c| c.0.as_str()).collect::<Vec<_>>(),
        ["plant.m[3]", "controller.m[3]", "plant.I[3]"]
    );
    assert_eq!(t[0].values, u[0].values);
    assert_ne!(t[0].result.t_end, u[0].result.t_end, "{:?} {:?}", t[0].result, u[0].result);
}

/// The project's plant and controller FMUs, or `None` (the test skips, saying so).
fn fmus() -> Option<(PathBuf, PathBuf)> {
    let (Some(plant), Some(ctrl)) = (cosim::built_fmus::fmu("biped_plant"), cosim::built_fmus::fmu("biped_controller"))
    else {
        eprintln!("skipped: build the FMUs with `cargo xtask fmu`");
        return None;
    };
    Some((plant, ctrl))
}

/// The `[run]` table of an FMU sweep with this plant and controller.
fn fmu_run(plant: &Path, controller: &Path) -> String {
    format!(
        "[run]\nengine = \"fmu\"\nplant_fmu = {:?}\ncontroller_fmu = {:?}\n",
        plant.display().to_string(),
        controller.display().to_string()
    )
}

#[test]
fn fmus_run_with_our_controller_and_a_third_partys() {
    let Some((plant, ctrl)) = fmus() else { return };
    let run = |controller: &Path, vary: &str| {
        let text = format!("{}steps = 2\n\n[[vary]]\n{vary}\n", fmu_run(&plant, controller));
        let s = sweep(&text);
        let rows = s.execute(2, &|_| {});
        assert_eq!(rows, s.execute(1, &|_| {}));
        rows
    };
    let ours = run(&ctrl, "name = \"plant.qd0[2]\"\noffset = [-1.5, 0.0]\npoints = 2");
    assert_eq!((ours[1].result.outcome, ours[1].result.steps), (Outcome::Converged, 2), "{:?}", ours[1]);
    assert_eq!(ours[0].result.outcome, Outcome::Fell, "{:?}", ours[0]);
    let third = cosim::built_fmus::workspace_root().join("tests/c/build/fmu/third_party_pd.fmu");
    if third.exists() {
        let rows = run(&third, "name = \"controller.kp_torso\"\nscale = [0.9, 1.0]\npoints = 2");
        assert!(rows.iter().all(|r| r.result.outcome != Outcome::Error), "{rows:?}");
    } else {
        eprintln!("third-party controller not built (tests/c/run.sh): skipped");
    }
}

/// Eq. 28 through the FMU engine (the master sets the plant's `d[i]` at each communication point)
/// and in process (inside the plant's integration), both with PD + gravity compensation: the
/// same outcomes, steps to the cycle, and end times within a communication step.
#[test]
fn the_disturbance_drives_the_plant_fmus_inputs_as_in_process() {
    let Some((plant, ctrl)) = fmus() else { return };
    let vary = "steps = 8\n\n[[vary]]\nname = \"disturbance.scale\"\nvalues = [0.0, 40.0, 150.0, 2000.0]\n";
    let fmu = sweep(&format!("{}{vary}", fmu_run(&plant, &ctrl)));
    let inp = sweep(&format!("{PD}{vary}"));
    let (a, b) = (fmu.execute(2, &|_| {}), inp.execute(2, &|_| {}));
    for (f, i) in a.iter().zip(&b) {
        let (f, i) = (&f.result, &i.result);
        assert_eq!((f.outcome, f.steps, f.steps_to_converge), (i.outcome, i.steps, i.steps_to_converge), "{f:?} {i:?}");
        assert!((f.t_end - i.t_end).abs() < 1.5e-3, "{f:?} {i:?}");
    }
    // measured: on the cycle from step 1, 6, 8; 2000 times the printed torques throw it at once
    let to_cycle: Vec<_> = a.iter().map(|r| r.result.steps_to_converge).collect();
    assert_eq!(to_cycle, vec![Some(1), Some(6), Some(8), None], "{a:?}");
    assert_eq!(a[3].result.outcome, Outcome::Fell);
}

#[test]
fn fmus_loaded_from_the_cache_give_the_same_rows() {
    let Some((plant, ctrl)) = fmus() else { return };
    let text = format!(
        "{}steps = 2\n\n[[vary]]\nname = \"plant.qd0[2]\"\noffset = [-1.5, 0.0]\npoints = 2\n",
        fmu_run(&plant, &ctrl)
    );
    let cache = std::env::temp_dir().join(format!("sweep-fmu-cache-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&cache);
    let mut cached = sweep(&text);
    cached.use_fmu_cache(&cache);
    let rows = cached.execute(2, &|_| {});
    assert_eq!(rows, sweep(&text).execute(1, &|_| {}));
    assert_eq!(rows[1].result.outcome, Outcome::Converged, "{:?}", rows[1]);
    // each archive unpacked once, under its content hash (two threads, one folder each)
    let mut names: Vec<String> =
        std::fs::read_dir(&cache).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    let mut hashes =
        vec![sweep::fmu_cache::content_hash(&plant).unwrap(), sweep::fmu_cache::content_hash(&ctrl).unwrap()];
    hashes.sort();
    assert_eq!(names, hashes);
    std::fs::remove_dir_all(&cache).unwrap();
}
