//! `cargo xtask <command>`:
//!
//! * `fmu [--all] [--test-features] [--profile NAME] [ID...]`: builds the cdylibs (the
//!   release profile unless `--profile` names another, e.g. `quick`, the test suite's) and packs
//!   `target/fmu/<modelIdentifier>.fmu` for every FMU of [`FMUS`] (only the
//!   products by default; `--all` adds the test FMUs; or name them).
//!   `--test-features` builds them with the dependency features of `cargo test
//!   --workspace` (`cargo build --workspace --lib --tests`): after that build in the same
//!   profile only the cdylibs compile (`scripts/test.sh`); without it, `-p` of each
//!   FMU's package and of `biped`, so that `cargo run -p biped` after it compiles nothing again.
//!   With the plant and the controller it also writes
//!   `target/fmu/biped_walk.ssp`: the two connected as an SSP 1.0 system
//!   (see [`ssp`]).
//! * `header [--check]`: regenerates `include/fmi2_biped.h` (or fails if it
//!   is out of date).
//! * `c-args ID`: prints the arguments of `tests/c/abi_check` for that FMU
//!   (GUID, step size, parameters to set, outputs to read, an unknown VR).

mod header;
mod ssp;

use fmi::model::CoSimModel;
use fmi::vars::{Causality, Start, VarType, Variability};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

/// One FMU the project builds.
struct FmuSpec {
    /// Cargo package of the cdylib.
    package: &'static str,
    /// Folder packed as the FMU's `resources/` (if it exists), relative to the workspace.
    resources: &'static str,
    /// Test FMUs are packed only on request.
    test_only: bool,
    /// `modelIdentifier`.
    id: fn() -> &'static str,
    /// `modelDescription.xml`.
    xml: fn() -> Result<String, String>,
    /// `documentation/index.html`.
    html: fn() -> String,
    /// `abi_check` arguments.
    c_args: fn() -> String,
    /// The model information.
    info: fn() -> fmi::vars::ModelInfo,
    /// The variable table.
    vars: fn() -> &'static [fmi::vars::Variable],
}

macro_rules! fmu {
    ($package:literal, $resources:literal, $test:expr, $model:ty) => {
        FmuSpec {
            package: $package,
            resources: $resources,
            test_only: $test,
            id: || <$model as CoSimModel>::info().model_identifier,
            xml: fmi::xml::try_model_description::<$model>,
            html: fmi::docs::documentation_html::<$model>,
            c_args: c_args::<$model>,
            info: <$model as CoSimModel>::info,
            vars: || <$model as CoSimModel>::variables().as_slice(),
        }
    };
}

/// Every FMU of the project: add the controller here.
const FMUS: &[FmuSpec] = &[
    #[cfg(feature = "plant")]
    fmu!("biped_plant", "plant/biped_plant/resources", false, biped_plant_model::PlantFmu),
    #[cfg(feature = "controller")]
    // The H-infinity gains (`biped synth`) and the limit-cycle samples (`biped limit-cycle --samples`).
    fmu!("biped_controller", "controller/resources", false, biped_controller_model::ControllerFmu),
    fmu!("fmi-testmodel", "fmi/fmi-testmodel/resources", true, fmi_testmodel::Oscillator),
];

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("workspace root").to_path_buf()
}

fn target_dir() -> PathBuf {
    match std::env::var_os("CARGO_TARGET_DIR") {
        Some(d) => {
            let d = PathBuf::from(d);
            if d.is_absolute() {
                d
            } else {
                root().join(d)
            }
        }
        None => root().join("target"),
    }
}

/// Arguments for `tests/c/abi_check`: every Real parameter set to its
/// start value, the Real outputs named q[..] (or the first six outputs), a
/// value reference no variable has.
fn c_args<M: CoSimModel>() -> String {
    let info = M::info();
    let vars = M::variables();
    let mut a = vec![
        format!("guid={}", info.guid),
        format!("h={:?}", info.default_experiment.step_size),
        "steps=10".to_string(),
    ];
    for v in vars.iter().filter(|v| v.causality == Causality::Parameter && v.ty == VarType::Real) {
        if let Some(Start::Real(x)) = v.start {
            a.push(format!("set={}:{x:?}", v.vr));
        }
    }
    let outs: Vec<_> = vars.outputs().filter(|v| v.ty == VarType::Real).collect();
    let q: Vec<_> = outs.iter().filter(|v| v.name.starts_with("q[")).collect();
    let chosen: Vec<_> = if q.is_empty() { outs.iter().take(6).collect() } else { q };
    for v in chosen {
        a.push(format!("out={}:{}", v.name, v.vr));
    }
    if let Some(v) = vars
        .iter()
        .find(|v| v.causality == Causality::Parameter && v.ty == VarType::Real && v.variability == Variability::Fixed)
    {
        a.push(format!("fixed={}", v.vr));
    }
    let bad = vars.iter().map(|v| v.vr).max().unwrap_or(0) + 1000;
    a.push(format!("bad={bad}"));
    a.join(" ")
}

fn pack(spec: &FmuSpec, so: &Path, out: &Path) -> Result<(), String> {
    use zip::write::SimpleFileOptions;
    let id = (spec.id)();
    let xml = (spec.xml)().map_err(|e| format!("{id}: {e}"))?;
    let html = (spec.html)();
    let lib = std::fs::read(so).map_err(|e| format!("{}: {e}", so.display()))?;
    let file = std::fs::File::create(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let mut z = zip::ZipWriter::new(file);
    let opts =
        SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated).unix_permissions(0o644);
    let e = |e: zip::result::ZipError| format!("{}: {e}", out.display());
    let io = |e: std::io::Error| format!("{}: {e}", out.display());
    z.start_file("modelDescription.xml", opts).map_err(e)?;
    z.write_all(xml.as_bytes()).map_err(io)?;
    z.add_directory("binaries/linux64/", opts).map_err(e)?;
    z.start_file(format!("binaries/linux64/{id}.so"), opts.unix_permissions(0o755)).map_err(e)?;
    z.write_all(&lib).map_err(io)?;
    z.add_directory("documentation/", opts).map_err(e)?;
    z.start_file("documentation/index.html", opts).map_err(e)?;
    z.write_all(html.as_bytes()).map_err(io)?;
    let res = root().join(spec.resources);
    if res.is_dir() {
        add_tree(&mut z, &res, "resources", opts)?;
    }
    z.finish().map_err(e)?;
    Ok(())
}

fn add_tree(
    z: &mut zip::ZipWriter<std::fs::File>,
    dir: &Path,
    prefix: &str,
    opts: zip::write::SimpleFileOptions,
) -> Result<(), String> {
    z.add_directory(format!("{prefix}/"), opts).map_err(|e| e.to_string())?;
    let mut entries: Vec<_> =
        std::fs::read_dir(dir).map_err(|e| format!("{}: {e}", dir.display()))?.filter_map(Result::ok).collect();
    entries.sort_by_key(|e| e.file_name());
    for entry in entries {
        let p = entry.path();
        let name = format!("{prefix}/{}", entry.file_name().to_string_lossy());
        if p.is_dir() {
            add_tree(z, &p, &name, opts)?;
        } else {
            z.start_file(name, opts).map_err(|e| e.to_string())?;
            z.write_all(&std::fs::read(&p).map_err(|e| format!("{}: {e}", p.display()))?).map_err(|e| e.to_string())?;
        }
    }
    Ok(())
}

/// The cargo profile of `--profile NAME` (or `--profile=NAME`), `release` without it, and the
/// arguments without that option.
fn profile_arg(args: &[String]) -> Result<(String, Vec<String>), String> {
    let mut profile = "release".to_string();
    let mut rest = Vec::new();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        if a == "--profile" {
            profile = it.next().ok_or("--profile needs a profile name (release, quick)")?.clone();
        } else if let Some(p) = a.strip_prefix("--profile=") {
            profile = p.to_string();
        } else {
            rest.push(a.clone());
        }
    }
    Ok((profile, rest))
}

fn cmd_fmu(args: &[String]) -> Result<(), String> {
    let (profile, args) = profile_arg(args)?;
    let all = args.iter().any(|a| a == "--all");
    let named: Vec<&String> = args.iter().filter(|a| !a.starts_with("--")).collect();
    let specs: Vec<&FmuSpec> = FMUS
        .iter()
        .filter(|s| {
            if named.is_empty() {
                all || !s.test_only
            } else {
                named.iter().any(|n| *n == (s.id)() || *n == s.package)
            }
        })
        .collect();
    if specs.is_empty() {
        let known: Vec<&str> = FMUS.iter().map(|s| (s.id)()).collect();
        return Err(format!("no such FMU; known: {}", known.join(", ")));
    }
    let mut build = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    build.current_dir(root()).args(["build", "--profile", &profile]);
    let packages: Vec<String> = if args.iter().any(|a| a == "--test-features") {
        ["--workspace", "--lib", "--tests"].map(String::from).to_vec()
    } else {
        // `biped` with them: its dependencies then have the features `cargo run -p biped` gives
        // them, and neither build invalidates the other's
        let mut p: Vec<String> = specs.iter().flat_map(|s| ["-p".to_string(), s.package.to_string()]).collect();
        p.extend(["-p".to_string(), "biped".to_string()]);
        p
    };
    build.args(&packages);
    eprintln!("xtask: cargo build --profile {profile} {}", packages.join(" "));
    let st = build.status().map_err(|e| format!("cannot run cargo: {e}"))?;
    if !st.success() {
        return Err(format!("cargo build failed ({st})"));
    }
    let out_dir = root().join("target").join("fmu");
    std::fs::create_dir_all(&out_dir).map_err(|e| format!("{}: {e}", out_dir.display()))?;
    let mut packed: Vec<(&FmuSpec, PathBuf)> = Vec::new();
    for s in specs {
        let lib_name = s.package.replace('-', "_");
        let so = target_dir().join(&profile).join(format!("lib{lib_name}.so"));
        let out = out_dir.join(format!("{}.fmu", (s.id)()));
        pack(s, &so, &out)?;
        println!("{}", out.display());
        packed.push((s, out));
    }
    let find = |id: &str| packed.iter().find(|(s, _)| (s.id)() == id);
    if let (Some(plant), Some(controller)) = (find("biped_plant"), find("biped_controller")) {
        let out = out_dir.join(format!("{SSP_NAME}.ssp"));
        write_ssp(&[("plant", plant.0, &plant.1), ("controller", controller.0, &controller.1)], &out)?;
        println!("{}", out.display());
    }
    Ok(())
}

/// Name of the SSP system of the plant and the controller.
const SSP_NAME: &str = "biped_walk";

/// Writes the SSP of these (element name, FMU, packed `.fmu`), connected by
/// name from their variable tables; the communication step and the tolerance
/// are the first one's default experiment's (the plant's `plant::hybrid::DEFAULT_STEP`,
/// the step of the `biped` master).
fn write_ssp(parts: &[(&str, &FmuSpec, &PathBuf)], out: &Path) -> Result<(), String> {
    let comps: Vec<ssp::Component> = parts
        .iter()
        .map(|(name, s, _)| ssp::Component {
            name,
            source: format!("resources/{}.fmu", (s.id)()),
            info: (s.info)(),
            vars: (s.vars)(),
        })
        .collect();
    let de = &comps[0].info.default_experiment;
    let text = ssp::ssd(SSP_NAME, &comps, de.step_size, de.tolerance)?;
    let files: Vec<(String, &Path)> =
        comps.iter().zip(parts).map(|(c, (_, _, p))| (c.source.clone(), p.as_path())).collect();
    ssp::pack(out, &text, &files)
}

fn cmd_header(args: &[String]) -> Result<(), String> {
    let text = header::generate(&root())?;
    let path = root().join(header::HEADER);
    if args.iter().any(|a| a == "--check") {
        let old = std::fs::read_to_string(&path).unwrap_or_default();
        if old != text {
            return Err(format!("{} is out of date: run `cargo xtask header`", path.display()));
        }
        println!("{} is up to date", path.display());
        return Ok(());
    }
    std::fs::write(&path, text).map_err(|e| format!("{}: {e}", path.display()))?;
    println!("{}", path.display());
    Ok(())
}

fn cmd_c_args(args: &[String]) -> Result<(), String> {
    let id = args.first().ok_or("usage: cargo xtask c-args ID")?;
    let spec = FMUS.iter().find(|s| (s.id)() == id || s.package == id).ok_or_else(|| format!("no FMU {id}"))?;
    println!("{}", (spec.c_args)());
    Ok(())
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let r = match args.first().map(String::as_str) {
        Some("fmu") => cmd_fmu(&args[1..]),
        Some("header") => cmd_header(&args[1..]),
        Some("c-args") => cmd_c_args(&args[1..]),
        _ => Err("usage: cargo xtask fmu [--all] [ID...] | header [--check] | c-args ID".into()),
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("xtask: {e}");
            ExitCode::FAILURE
        }
    }
}
