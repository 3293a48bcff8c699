//! A bad spec is refused before any run, with the line of the fault: unknown quantities, empty
//! ranges, parameters the engine (the in-process model, or the FMU) does not have.

use sweep::spec::SpecError;
use sweep::Sweep;

fn refused(text: &str) -> SpecError {
    match Sweep::parse(text, Default::default()) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e,
    }
}

const RUN: &str = "[run]\nengine = \"in-process\"\nlaw = \"pd\"\nsteps = 3\n";

fn with_vary(vary: &str) -> String {
    format!("{RUN}\n[[vary]]\n{vary}\n")
}

#[test]
fn an_unknown_quantity_names_its_line() {
    let e = refused(&with_vary("name = \"robot.m[3]\"\nscale = [0.9, 1.1]\npoints = 3"));
    assert_eq!(e.line, Some(7), "{e}");
    assert!(e.message.contains("unknown quantity \"robot.m[3]\""), "{e}");
    let e = refused(&with_vary("name = \"disturbance.peak\"\nrange = [0.0, 1.0]\npoints = 3"));
    assert_eq!(e.line, Some(7), "{e}");
    assert!(e.message.contains("disturbance.scale"), "{e}");
}

#[test]
fn an_empty_range_names_its_line() {
    let e = refused(&with_vary("name = \"plant.phi\"\nrange = [0.1, 0.0]\npoints = 3"));
    assert_eq!(e.line, Some(8), "{e}");
    assert!(e.message.contains("empty range"), "{e}");
    let e = refused(&with_vary("name = \"plant.phi\"\nrange = [0.0, 0.1]\npoints = 0"));
    assert_eq!(e.line, Some(9), "{e}");
    assert!(e.message.contains("empty range (points = 0)"), "{e}");
    let e = refused(&with_vary("name = \"plant.phi\"\nvalues = []"));
    assert_eq!(e.line, Some(8), "{e}");
    assert!(e.message.contains("empty range"), "{e}");
}

#[test]
fn a_parameter_the_model_does_not_have_names_its_line() {
    // in process: the plant FMU's names (m[1..6]); m[7] is not one
    let e = refused(&with_vary("name = \"plant.m[7]\"\nscale = [0.9, 1.1]\npoints = 3"));
    assert_eq!(e.line, Some(7), "{e}");
    assert!(e.message.contains("plant.m[7]") && e.message.contains("no such parameter"), "{e}");
    let e = refused(&format!("{RUN}\n[set]\n\"controller.Kp9\" = 1.0\n"));
    assert_eq!(e.line, Some(7), "{e}");
    assert!(e.message.contains("Kp9"), "{e}");
}

#[test]
fn a_parameter_the_fmu_does_not_have_names_its_line() {
    let Some(plant) = cosim::built_fmus::fmu("biped_plant") else {
        eprintln!("skipped: build the FMUs with `cargo xtask fmu`");
        return;
    };
    let controller = cosim::built_fmus::fmu("biped_controller").expect("built with the plant");
    let run = format!(
        "[run]\nengine = \"fmu\"\nplant_fmu = {:?}\ncontroller_fmu = {:?}\nsteps = 3\n",
        plant.display().to_string(),
        controller.display().to_string()
    );
    let e = refused(&format!("{run}\n[[vary]]\nname = \"plant.mass[3]\"\nscale = [0.9, 1.1]\npoints = 2\n"));
    assert_eq!(e.line, Some(8), "{e}");
    assert!(e.message.contains("the plant FMU") && e.message.contains("has no variable \"mass[3]\""), "{e}");
    let e = refused(&format!("{run}\n[[vary]]\nname = \"plant.q[1]\"\noffset = [0.0, 0.1]\npoints = 2\n"));
    assert!(e.message.contains("not a parameter or an input"), "{e}");
    // and good ones are accepted: eq. 28 drives our plant's inputs d[i]
    let ok = format!("{run}\n[[vary]]\nname = \"controller.C\"\nvalues = [0.03, 0.15]\n");
    assert_eq!(Sweep::parse(&ok, Default::default()).unwrap().runs(), 2);
    let ok = format!("{run}\n[[vary]]\nname = \"disturbance.scale\"\nvalues = [1.0, 2.0, 4.0]\n");
    assert_eq!(Sweep::parse(&ok, Default::default()).unwrap().runs(), 3);
}

#[test]
fn the_form_of_the_spec_is_checked_with_lines() {
    let e = refused("[run]\nengine = \"in-process\"\nlaw = \"pd\"\nsteps = 3\ncolour = 1\n");
    assert_eq!(e.line, Some(5), "{e}");
    assert!(e.message.contains("unknown field `colour`"), "{e}");
    let e = refused("[run]\nengine = \"in-process\"\nlaw = \"pid\"\nsteps = 3\n");
    assert_eq!(e.line, Some(3), "{e}");
    let e = refused(&format!("{RUN}\n[sampling]\nmethod = \"random\"\nruns = 5\n\n[[vary]]\nname = \"plant.phi\"\nrange = [0.0, 0.1]\npoints = 3\n"));
    assert_eq!(e.line, Some(13), "{e}");
    assert!(e.message.contains("points is for method = \"grid\""), "{e}");
    let e = refused(&with_vary("name = \"plant.phi\"\nrange = [0.0, 0.1]\noffset = [0.0, 0.1]\npoints = 2"));
    assert_eq!(e.line, Some(9), "{e}");
    let e = refused(&format!(
        "{}\n[[vary]]\nname = \"plant.phi\"\nvalues = [0.0]\n",
        with_vary("name = \"plant.phi\"\nvalues = [0.1]")
    ));
    assert!(e.message.contains("varied twice (first on line 7)"), "{e}");
}

#[test]
fn every_in_process_example_spec_is_accepted() {
    // the examples the docs run (those through the FMUs need the built FMUs: tests/runs.rs)
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/sweeps");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let text = std::fs::read_to_string(&path).unwrap();
        if path.extension().is_some_and(|e| e == "toml") && text.contains("engine = \"in-process\"") {
            Sweep::parse(&text, Default::default()).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            n += 1;
        }
    }
    assert!(n >= 6, "{n} in-process example specs");
}

#[test]
fn every_fmu_example_spec_is_accepted_with_the_built_fmus() {
    // their paths are relative to the workspace root, where the docs run them
    let Some(fmus) = cosim::built_fmus::fmu_dir() else {
        eprintln!("skipped: build the FMUs with `cargo xtask fmu`");
        return;
    };
    let root = cosim::built_fmus::workspace_root();
    let mut n = 0;
    for entry in std::fs::read_dir(root.join("examples/sweeps")).unwrap() {
        let path = entry.unwrap().path();
        let text = std::fs::read_to_string(&path).unwrap();
        if !(path.extension().is_some_and(|e| e == "toml") && text.contains("engine = \"fmu\"")) {
            continue;
        }
        let text = text
            .replace("\"target/fmu/", &format!("\"{}/", fmus.display()))
            .replace("\"tests/", &format!("\"{}/tests/", root.display()));
        if text.contains("third_party_pd.fmu") && !root.join("tests/c/build/fmu/third_party_pd.fmu").exists() {
            eprintln!("{}: the third-party controller is not built (tests/c/run.sh): skipped", path.display());
            continue;
        }
        Sweep::parse(&text, Default::default()).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        n += 1;
    }
    assert!(n >= 2, "{n} FMU example specs");
}
