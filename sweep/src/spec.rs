//! The sweep spec (`docs/sweeps.md`): a TOML file of the run, the quantities that vary and how they are sampled, parsed and checked for form with every error naming its line.
//!
//! The names of the quantities are checked against the engine that runs them in
//! [`crate::engine::Engine::check`]; this module checks the rest: the sections and their keys, the
//! prefixes (`plant.`, `controller.`, `disturbance.`), ranges that hold at least one value, the
//! sampling and the run length.

use std::collections::BTreeMap;
use std::fmt;
use std::ops::Range;
use std::path::PathBuf;

use serde::Deserialize;
use toml::Spanned;

/// A spec that cannot run: where (1-based line of the spec, if known) and why.
#[derive(Debug, Clone, PartialEq)]
pub struct SpecError {
    pub line: Option<usize>,
    pub message: String,
}

impl fmt::Display for SpecError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(l) => write!(f, "line {l}: {}", self.message),
            None => f.write_str(&self.message),
        }
    }
}

impl std::error::Error for SpecError {}

/// The fields of eq. 28's disturbance a spec may set (`disturbance.NAME`): not one FMU variable.
pub const DISTURBANCE_FIELDS: [&str; 3] = ["scale", "t_f", "sigma"];

/// What a quantity sets.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Target {
    /// A plant FMU variable (a parameter, or the initial state `q0[i]`, `qd0[i]`).
    Plant(String),
    /// A controller FMU variable.
    Controller(String),
    /// A field of eq. 28's disturbance torques on joints 2-6 ([`DISTURBANCE_FIELDS`]).
    Disturbance(String),
}

impl Target {
    /// `plant.NAME`, `controller.NAME` or `disturbance.NAME`.
    pub fn parse(s: &str) -> Result<Target, String> {
        let (side, name) = s.split_once('.').ok_or_else(|| {
            format!("unknown quantity {s:?}: a quantity is plant.NAME, controller.NAME or disturbance.NAME")
        })?;
        if name.is_empty() {
            return Err(format!("unknown quantity {s:?}: empty name"));
        }
        match side {
            "plant" => Ok(Target::Plant(name.into())),
            "controller" => Ok(Target::Controller(name.into())),
            "disturbance" if DISTURBANCE_FIELDS.contains(&name) => Ok(Target::Disturbance(name.into())),
            "disturbance" => Err(format!(
                "unknown quantity {s:?}: the disturbance (eq. 28) has {}",
                DISTURBANCE_FIELDS.map(|f| format!("disturbance.{f}")).join(", ")
            )),
            _ => Err(format!("unknown quantity {s:?}: a quantity is plant.NAME, controller.NAME or disturbance.NAME")),
        }
    }

    /// The column of the result table: the spec's own spelling.
    pub fn column(&self) -> String {
        match self {
            Target::Plant(n) => format!("plant.{n}"),
            Target::Controller(n) => format!("controller.{n}"),
            Target::Disturbance(n) => format!("disturbance.{n}"),
        }
    }
}

/// How a range relates to the quantity's nominal value (the gait's, after `[set]`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Relative {
    /// `range`: the values themselves.
    Absolute,
    /// `offset`: added to the nominal value.
    Offset,
    /// `scale`: factors on the nominal value.
    Scale,
}

/// The values of one quantity.
#[derive(Debug, Clone, PartialEq)]
pub enum Values {
    /// `values = [...]`: these, in order (grid) or drawn with equal chances (random).
    List(Vec<f64>),
    /// `range`, `offset` or `scale = [lo, hi]`: `points` evenly spaced values from `lo` to `hi`
    /// (grid) or uniform in `[lo, hi)` (random).
    Range { lo: f64, hi: f64, points: Option<usize>, relative: Relative },
}

/// A varied quantity.
#[derive(Debug, Clone, PartialEq)]
pub struct Quantity {
    /// What it sets, and the other targets that take the same value (`also`).
    pub targets: Vec<Target>,
    pub values: Values,
    /// The line of its `name`.
    pub line: usize,
}

/// How the runs are chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sampling {
    /// Every combination; the first quantity varies slowest.
    Grid,
    /// `runs` runs; run `i` draws its values from a generator seeded by `(seed, i)`.
    Random { runs: usize, seed: u64 },
}

/// What runs the closed loop.
#[derive(Debug, Clone, PartialEq)]
pub enum EngineSpec {
    /// The project's laws in process: the zero-order-hold loop of `analysis` at the FMUs'
    /// communication step, PD + gravity compensation (`law = "pd"`) or the hybrid controller.
    /// `gains`: which H-infinity design the hybrid controller runs ([`Gains`]).
    InProcess { hybrid: bool, gains: Gains },
    /// Any plant and controller FMU through the co-simulation engine (paths relative to the
    /// working directory).
    Fmu { plant: PathBuf, controller: Option<PathBuf> },
}

/// The H-infinity design of an in-process hybrid sweep (`[run] gains`).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum Gains {
    /// `"gait"` (the default): the gait's own (`controller/resources/gains/GAIT.json`), else the
    /// paper's.
    #[default]
    Gait,
    /// `"paper"`: the paper's design (`controller/resources/hinf_gains.json`).
    Paper,
    /// Any other value: a gains file of `biped synth` (relative to the working directory).
    File(PathBuf),
}

/// What a run's post-collision states are compared with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reference {
    /// The previous post-collision state (the start for the first): any period-one cycle.
    Successive,
    /// The gait's fixed point (of the in-process loop at the spec's step for `engine =
    /// "in-process"`, the gait file's for FMUs).
    FixedPoint,
}

/// When a run has reached the cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Classify {
    pub reference: Reference,
    /// Max-norm of the state difference (rad, rad/s) below which a step is on the cycle.
    pub tol: f64,
}

/// A parsed spec.
#[derive(Debug, Clone, PartialEq)]
pub struct Spec {
    pub engine: EngineSpec,
    /// The gait (`biped gait-design --list`) whose parameters and fixed point the runs start from.
    pub gait: String,
    /// Steps per run.
    pub steps: usize,
    /// Longest simulated time per run, s.
    pub t_max: f64,
    /// Communication step, s.
    pub step: f64,
    pub sampling: Sampling,
    pub quantities: Vec<Quantity>,
    /// Values set on every run (before the varied ones), with their lines.
    pub set: Vec<(Target, f64, usize)>,
    pub classify: Classify,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSpec {
    run: RawRun,
    sampling: Option<RawSampling>,
    #[serde(default)]
    vary: Vec<RawQuantity>,
    #[serde(default)]
    set: BTreeMap<Spanned<String>, Spanned<f64>>,
    classify: Option<RawClassify>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRun {
    engine: Spanned<String>,
    law: Option<Spanned<String>>,
    plant_fmu: Option<Spanned<String>>,
    controller_fmu: Option<Spanned<String>>,
    gait: Option<String>,
    steps: Spanned<i64>,
    t_max: Option<Spanned<f64>>,
    step: Option<Spanned<f64>>,
    gains: Option<Spanned<String>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSampling {
    method: Spanned<String>,
    runs: Option<Spanned<i64>>,
    seed: Option<Spanned<i64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawQuantity {
    name: Spanned<String>,
    values: Option<Spanned<Vec<f64>>>,
    range: Option<Spanned<Vec<f64>>>,
    offset: Option<Spanned<Vec<f64>>>,
    scale: Option<Spanned<Vec<f64>>>,
    points: Option<Spanned<i64>>,
    #[serde(default)]
    also: Vec<Spanned<String>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawClassify {
    reference: Option<Spanned<String>>,
    tol: Option<Spanned<f64>>,
}

/// The most runs a spec may ask for.
pub const MAX_RUNS: usize = 100_000_000;

/// The default longest time per run: this many seconds per step.
pub const T_MAX_PER_STEP: f64 = 5.0;

impl Spec {
    /// Loads the FMUs from other paths than the spec's `plant_fmu` and `controller_fmu` (copies
    /// of the same archives elsewhere, e.g. on a dask worker), where given. An error for an
    /// in-process spec, or for a controller where the spec has none.
    pub fn replace_fmus(&mut self, plant: Option<PathBuf>, controller: Option<PathBuf>) -> Result<(), String> {
        if plant.is_none() && controller.is_none() {
            return Ok(());
        }
        let EngineSpec::Fmu { plant: p, controller: c } = &mut self.engine else {
            return Err("--plant-fmu and --controller-fmu need engine = \"fmu\"".into());
        };
        if let Some(new) = plant {
            *p = new;
        }
        if let Some(new) = controller {
            let c = c.as_mut().ok_or("--controller-fmu: the spec has no controller_fmu")?;
            *c = new;
        }
        Ok(())
    }

    /// Parses and checks `text`.
    pub fn parse(text: &str) -> Result<Spec, SpecError> {
        let raw: RawSpec = toml::from_str(text).map_err(|e| {
            let line = e.span().map(|s| line_of(text, s.start));
            SpecError { line, message: e.message().to_string() }
        })?;
        let at = |span: Range<usize>, message: String| SpecError { line: Some(line_of(text, span.start)), message };
        let r = &raw.run;
        let engine = match r.engine.get_ref().as_str() {
            "in-process" => {
                if let Some(f) = r.plant_fmu.as_ref().or(r.controller_fmu.as_ref()) {
                    return Err(at(f.span(), "plant_fmu and controller_fmu need engine = \"fmu\"".into()));
                }
                let law = r.law.as_ref().ok_or_else(|| {
                    at(r.engine.span(), "engine = \"in-process\" needs law = \"pd\" or \"hybrid\"".into())
                })?;
                let gains = match r.gains.as_ref().map(|g| g.get_ref().as_str()) {
                    None | Some("gait") => Gains::Gait,
                    Some("paper") => Gains::Paper,
                    Some(file) => Gains::File(PathBuf::from(file)),
                };
                match law.get_ref().as_str() {
                    "pd" => EngineSpec::InProcess { hybrid: false, gains },
                    "hybrid" => EngineSpec::InProcess { hybrid: true, gains },
                    other => return Err(at(law.span(), format!("unknown law {other:?}: \"pd\" or \"hybrid\""))),
                }
            }
            "fmu" => {
                if let Some(g) = &r.gains {
                    return Err(at(
                        g.span(),
                        "gains is for engine = \"in-process\"; the controller FMU takes the gains made with its parameters from its resources".into(),
                    ));
                }
                if let Some(l) = &r.law {
                    return Err(at(
                        l.span(),
                        "law is for engine = \"in-process\"; an FMU controller's law is its own parameter (e.g. controller.law in [set])".into(),
                    ));
                }
                let plant = r
                    .plant_fmu
                    .as_ref()
                    .ok_or_else(|| at(r.engine.span(), "engine = \"fmu\" needs plant_fmu".into()))?;
                EngineSpec::Fmu {
                    plant: PathBuf::from(plant.get_ref()),
                    controller: r.controller_fmu.as_ref().map(|c| PathBuf::from(c.get_ref())),
                }
            }
            other => return Err(at(r.engine.span(), format!("unknown engine {other:?}: \"in-process\" or \"fmu\""))),
        };
        let steps = *r.steps.get_ref();
        if steps < 1 {
            return Err(at(r.steps.span(), format!("steps must be >= 1, not {steps}")));
        }
        let step = r.step.as_ref().map_or(Ok(analysis::walking::DEFAULT_STEP), |s| {
            let v = *s.get_ref();
            if v.is_finite() && v > 0.0 {
                Ok(v)
            } else {
                Err(at(s.span(), format!("step must be finite and > 0, not {v}")))
            }
        })?;
        let t_max = r.t_max.as_ref().map_or(Ok(T_MAX_PER_STEP * steps as f64), |s| {
            let v = *s.get_ref();
            if v > 0.0 {
                Ok(v)
            } else {
                Err(at(s.span(), format!("t_max must be > 0, not {v}")))
            }
        })?;
        let sampling = match &raw.sampling {
            None => Sampling::Grid,
            Some(s) => match s.method.get_ref().as_str() {
                "grid" => {
                    if let Some(x) = &s.runs {
                        return Err(at(
                            x.span(),
                            "runs is for method = \"random\" (a grid has every combination)".into(),
                        ));
                    }
                    Sampling::Grid
                }
                "random" => {
                    let runs =
                        s.runs.as_ref().ok_or_else(|| at(s.method.span(), "method = \"random\" needs runs".into()))?;
                    let n = *runs.get_ref();
                    if n < 1 || n as u64 > MAX_RUNS as u64 {
                        return Err(at(runs.span(), format!("runs must be 1 to {MAX_RUNS}, not {n}")));
                    }
                    let seed = s.seed.as_ref().map_or(Ok(0), |x| {
                        u64::try_from(*x.get_ref()).map_err(|_| at(x.span(), "seed must be >= 0".into()))
                    })?;
                    Sampling::Random { runs: n as usize, seed }
                }
                other => return Err(at(s.method.span(), format!("unknown method {other:?}: \"grid\" or \"random\""))),
            },
        };
        let mut quantities = Vec::new();
        for q in &raw.vary {
            quantities.push(quantity(text, q, sampling)?);
        }
        let mut seen = BTreeMap::new();
        for q in &quantities {
            for t in &q.targets {
                if let Some(l) = seen.insert(t.clone(), q.line) {
                    return Err(SpecError {
                        line: Some(q.line),
                        message: format!("{} is varied twice (first on line {l})", t.column()),
                    });
                }
            }
        }
        let mut set = Vec::new();
        for (k, v) in &raw.set {
            let line = line_of(text, k.span().start);
            let t = Target::parse(k.get_ref()).map_err(|m| SpecError { line: Some(line), message: m })?;
            if let Some(l) = seen.get(&t) {
                return Err(SpecError {
                    line: Some(line),
                    message: format!("{} is set and varied (line {l})", t.column()),
                });
            }
            if !v.get_ref().is_finite() {
                return Err(at(v.span(), format!("{} must be finite", t.column())));
            }
            set.push((t, *v.get_ref(), line));
        }
        let mut classify = Classify { reference: Reference::Successive, tol: analysis::experiment::ON_CYCLE_TOL };
        if let Some(c) = &raw.classify {
            if let Some(r) = &c.reference {
                classify.reference = match r.get_ref().as_str() {
                    "successive" => Reference::Successive,
                    "fixed-point" => Reference::FixedPoint,
                    other => {
                        return Err(at(
                            r.span(),
                            format!("unknown reference {other:?}: \"successive\" or \"fixed-point\""),
                        ))
                    }
                };
            }
            if let Some(t) = &c.tol {
                if !(t.get_ref().is_finite() && *t.get_ref() > 0.0) {
                    return Err(at(t.span(), format!("tol must be finite and > 0, not {}", t.get_ref())));
                }
                classify.tol = *t.get_ref();
            }
        }
        let spec = Spec {
            engine,
            gait: r.gait.clone().unwrap_or_else(|| controller::gaits::DEFAULT_GAIT.into()),
            steps: steps as usize,
            t_max,
            step,
            sampling,
            quantities,
            set,
            classify,
        };
        let n = spec
            .checked_runs()
            .ok_or_else(|| SpecError { line: None, message: format!("the grid has more than {MAX_RUNS} runs") })?;
        if n == 0 {
            return Err(SpecError { line: None, message: "the sweep has no runs".into() });
        }
        Ok(spec)
    }

    fn checked_runs(&self) -> Option<usize> {
        match self.sampling {
            Sampling::Random { runs, .. } => Some(runs),
            Sampling::Grid => {
                let mut n = 1usize;
                for q in &self.quantities {
                    n = n.checked_mul(q.values.len())?;
                }
                (n <= MAX_RUNS).then_some(n)
            }
        }
    }

    /// The number of runs.
    pub fn runs(&self) -> usize {
        self.checked_runs().expect("checked by parse")
    }
}

impl Values {
    /// The number of values on a grid (a random draw has no count).
    pub fn len(&self) -> usize {
        match self {
            Values::List(v) => v.len(),
            Values::Range { points, .. } => points.unwrap_or(1),
        }
    }

    /// Whether there are no values (never, for a parsed spec).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

fn quantity(text: &str, q: &RawQuantity, sampling: Sampling) -> Result<Quantity, SpecError> {
    let line = line_of(text, q.name.span().start);
    let at = |span: Range<usize>, message: String| SpecError { line: Some(line_of(text, span.start)), message };
    let name = q.name.get_ref();
    let mut targets = vec![Target::parse(name).map_err(|m| SpecError { line: Some(line), message: m })?];
    for a in &q.also {
        targets.push(Target::parse(a.get_ref()).map_err(|m| at(a.span(), m))?);
    }
    let given: Vec<(&Spanned<Vec<f64>>, Option<Relative>)> = [
        (&q.values, None),
        (&q.range, Some(Relative::Absolute)),
        (&q.offset, Some(Relative::Offset)),
        (&q.scale, Some(Relative::Scale)),
    ]
    .into_iter()
    .filter_map(|(v, r)| v.as_ref().map(|v| (v, r)))
    .collect();
    let (v, rel) = match given.as_slice() {
        [one] => *one,
        [] => {
            return Err(SpecError {
                line: Some(line),
                message: format!("{name}: give one of values, range, offset, scale"),
            })
        }
        [_, second, ..] => {
            return Err(at(second.0.span(), format!("{name}: give only one of values, range, offset, scale")));
        }
    };
    if let Some(x) = v.get_ref().iter().find(|x| !x.is_finite()) {
        return Err(at(v.span(), format!("{name}: {x} is not a finite number")));
    }
    let values = match rel {
        None => {
            if let Some(p) = &q.points {
                return Err(at(p.span(), format!("{name}: points is for a range (the list has its values)")));
            }
            if v.get_ref().is_empty() {
                return Err(at(v.span(), format!("{name}: empty range (values = [])")));
            }
            Values::List(v.get_ref().clone())
        }
        Some(relative) => {
            let &[lo, hi] = v.get_ref().as_slice() else {
                return Err(at(v.span(), format!("{name}: a range is [lo, hi], got {} numbers", v.get_ref().len())));
            };
            if lo > hi {
                return Err(at(v.span(), format!("{name}: empty range [{lo}, {hi}] (lo > hi)")));
            }
            let points = match (&q.points, sampling) {
                (Some(p), Sampling::Random { .. }) => {
                    return Err(at(
                        p.span(),
                        format!("{name}: points is for method = \"grid\" (random draws are uniform)"),
                    ))
                }
                (Some(p), Sampling::Grid) => {
                    let n = *p.get_ref();
                    if n < 1 {
                        return Err(at(p.span(), format!("{name}: empty range (points = {n})")));
                    }
                    if n > 1 && lo == hi {
                        return Err(at(p.span(), format!("{name}: {n} points on the empty range [{lo}, {hi}]")));
                    }
                    Some(n as usize)
                }
                (None, Sampling::Grid) => {
                    return Err(SpecError { line: Some(line), message: format!("{name}: a grid range needs points") })
                }
                (None, Sampling::Random { .. }) => None,
            };
            if matches!(sampling, Sampling::Random { .. }) && lo == hi {
                return Err(at(v.span(), format!("{name}: empty range [{lo}, {hi}) to draw from")));
            }
            Values::Range { lo, hi, points, relative }
        }
    };
    Ok(Quantity { targets, values, line })
}

/// The 1-based line of byte `pos` of `text`.
pub fn line_of(text: &str, pos: usize) -> usize {
    1 + text.as_bytes()[..pos.min(text.len())].iter().filter(|&&b| b == b'\n').count()
}
