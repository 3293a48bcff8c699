//! `modelDescription.xml` (FMI 2.0, Co-Simulation, and Model Exchange where the model has it) from a model's
//! [`ModelInfo`](crate::vars::ModelInfo) and [`VariableTable`](crate::vars::VariableTable).
//!
//! * `ModelVariables` are written in table order; the `index` attributes of
//!   `ModelStructure` are 1-based positions in that list.
//! * `ModelStructure/Outputs` lists every output; `Derivatives` (Model
//!   Exchange) every variable with a `derivative` attribute, in table order
//!   (the order of the continuous state vector); `InitialUnknowns` every
//!   output or derivative with `initial` approx/calculated, every such state
//!   and every calculated parameter (FMI 2.0, section 2.2.8), in ascending
//!   index order. Each unknown's `dependencies` are the table's
//!   ([`Variable::dependencies`] for `Outputs` and `Derivatives`, the inputs
//!   and continuous states at a communication point or in Continuous-Time
//!   Mode; [`Variable::initial_dependencies`] for `InitialUnknowns`, the
//!   inputs and `initial="exact"` variables), as
//!   ascending indices; where the table has none the attribute is left out
//!   ("depends on every known"). No `dependenciesKind` is written: its
//!   default, "dependent" (no particular structure), is always right, and
//!   the finer kinds claim a linear dependency, which the models here do not
//!   have in every law and contact.
//! * Reals are written in Rust's shortest round-trip form; a non-finite
//!   start, min or max is an error (XML Schema would read "inf" as text).
//! * The capability flags match what the layer implements.

#![warn(missing_docs)]

use crate::logging::all_categories;
use crate::model::CoSimModel;
use crate::vars::{Causality, Initial, Start, VarType, Variability, Variable};
use std::fmt::Write;

/// Name and version written as `generationTool`.
pub const GENERATION_TOOL: &str = concat!("biped-cosim fmi ", env!("CARGO_PKG_VERSION"));

/// Escapes text for an XML attribute value.
pub fn escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for ch in s.chars() {
        match ch {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&apos;"),
            '\n' => o.push_str("&#10;"),
            '\r' => o.push_str("&#13;"),
            '\t' => o.push_str("&#9;"),
            c if (c as u32) < 0x20 => {} // not representable in XML 1.0
            c => o.push(c),
        }
    }
    o
}

/// An f64 as XML Schema `xs:double`, shortest round-trip digits.
pub fn real(x: f64) -> Result<String, String> {
    if x.is_finite() {
        Ok(format!("{x:?}"))
    } else {
        Err(format!("{x} cannot be written to modelDescription.xml"))
    }
}

/// The causality attribute value.
pub fn causality_name(c: Causality) -> &'static str {
    match c {
        Causality::Parameter => "parameter",
        Causality::CalculatedParameter => "calculatedParameter",
        Causality::Input => "input",
        Causality::Output => "output",
        Causality::Local => "local",
        Causality::Independent => "independent",
    }
}

/// The variability attribute value.
pub fn variability_name(v: Variability) -> &'static str {
    match v {
        Variability::Constant => "constant",
        Variability::Fixed => "fixed",
        Variability::Tunable => "tunable",
        Variability::Discrete => "discrete",
        Variability::Continuous => "continuous",
    }
}

/// The initial attribute value.
pub fn initial_name(i: Initial) -> &'static str {
    match i {
        Initial::Exact => "exact",
        Initial::Approx => "approx",
        Initial::Calculated => "calculated",
    }
}

/// A start value as attribute text.
pub fn start_text(s: &Start) -> Result<String, String> {
    Ok(match s {
        Start::Real(x) => real(*x)?,
        Start::Integer(i) => i.to_string(),
        Start::Boolean(b) => b.to_string(),
        Start::String(s) => escape(s),
    })
}

/// Is `initial` allowed for this causality/variability (FMI 2.0, table of section 2.2.7)?
pub fn initial_allowed(v: &Variable) -> bool {
    !matches!(v.causality, Causality::Input | Causality::Independent) && v.variability != Variability::Constant
}

/// 1-based indices of the outputs and of the initial unknowns (an output or state derivative
/// with `initial` approx or calculated, a calculated parameter, or a continuous state of that
/// kind).
pub fn structure_indices(vars: &[Variable]) -> (Vec<usize>, Vec<usize>) {
    let outputs =
        vars.iter().enumerate().filter(|(_, v)| v.causality == Causality::Output).map(|(i, _)| i + 1).collect();
    let state = |v: &Variable| {
        matches!(v.initial, Some(Initial::Approx) | Some(Initial::Calculated))
            && vars.iter().any(|d| d.derivative == Some(v.vr))
    };
    let initial =
        vars.iter().enumerate().filter(|(_, v)| v.is_initial_unknown() || state(v)).map(|(i, _)| i + 1).collect();
    (outputs, initial)
}

/// 1-based indices of the state derivatives (Model Exchange), in table order.
pub fn derivative_indices(vars: &[Variable]) -> Vec<usize> {
    vars.iter().enumerate().filter(|(_, v)| v.derivative.is_some()).map(|(i, _)| i + 1).collect()
}

/// 1-based index of the variable with value reference `vr`.
fn index_of(vars: &[Variable], vr: u32) -> Result<usize, String> {
    vars.iter().position(|v| v.vr == vr).map(|i| i + 1).ok_or(format!("no variable has value reference {vr}"))
}

/// The ` dependencies="..."` attribute of an unknown: the 1-based indices of the value
/// references `deps`, ascending (nothing for `None`, "depends on every known").
fn dependencies_attribute(vars: &[Variable], deps: Option<&Vec<u32>>) -> Result<String, String> {
    let Some(deps) = deps else { return Ok(String::new()) };
    let mut idx = deps.iter().map(|vr| index_of(vars, *vr)).collect::<Result<Vec<_>, _>>()?;
    idx.sort_unstable();
    let list: Vec<String> = idx.iter().map(usize::to_string).collect();
    Ok(format!(" dependencies=\"{}\"", list.join(" ")))
}

fn bound(v: &Variable, x: f64) -> Result<String, String> {
    if v.ty == VarType::Integer {
        if x.fract() != 0.0 || x.abs() > i32::MAX as f64 {
            return Err(format!("{}: bound {x} is not an Integer", v.name));
        }
        Ok(format!("{}", x as i64))
    } else {
        real(x).map_err(|e| format!("{}: {e}", v.name))
    }
}

fn scalar_variable(o: &mut String, v: &Variable, vars: &[Variable]) -> Result<(), String> {
    let _ = write!(
        o,
        "    <ScalarVariable name=\"{}\" valueReference=\"{}\" description=\"{}\" causality=\"{}\" variability=\"{}\"",
        escape(&v.name),
        v.vr,
        escape(&v.description),
        causality_name(v.causality),
        variability_name(v.variability)
    );
    if let Some(i) = v.initial.filter(|_| initial_allowed(v)) {
        let _ = write!(o, " initial=\"{}\"", initial_name(i));
    }
    let _ = write!(o, ">\n      <{}", v.ty.name());
    if let Some(s) = &v.start {
        let _ = write!(o, " start=\"{}\"", start_text(s).map_err(|e| format!("{}: {e}", v.name))?);
    }
    if matches!(v.ty, VarType::Real | VarType::Integer) {
        if let Some(u) = v.unit.filter(|_| v.ty == VarType::Real) {
            let _ = write!(o, " unit=\"{}\"", escape(u));
        }
        if let Some(x) = v.derivative {
            let _ = write!(o, " derivative=\"{}\"", index_of(vars, x).map_err(|e| format!("{}: {e}", v.name))?);
        }
        if let Some(x) = v.min {
            let _ = write!(o, " min=\"{}\"", bound(v, x)?);
        }
        if let Some(x) = v.max {
            let _ = write!(o, " max=\"{}\"", bound(v, x)?);
        }
    }
    o.push_str("/>\n    </ScalarVariable>\n");
    Ok(())
}

/// `modelDescription.xml`, or why it cannot be written (a non-finite
/// number, a unit used but not defined).
pub fn try_model_description<M: CoSimModel>() -> Result<String, String> {
    let info = M::info();
    let me = M::model_exchange();
    let vars = M::variables().as_slice();
    for v in vars {
        if let Some(u) = v.unit {
            if !info.units.iter().any(|d| d.name == u) {
                return Err(format!("{}: unit \"{u}\" is not in ModelInfo::units", v.name));
            }
        }
    }
    let mut o = String::new();
    o.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let _ = writeln!(
        o,
        "<fmiModelDescription fmiVersion=\"2.0\" modelName=\"{}\" guid=\"{}\" description=\"{}\" author=\"{}\" version=\"{}\" generationTool=\"{}\" variableNamingConvention=\"structured\" numberOfEventIndicators=\"{}\">",
        escape(info.model_name),
        escape(info.guid),
        escape(info.description),
        escape(info.author),
        escape(info.version),
        escape(GENERATION_TOOL),
        me.as_ref().map_or(0, |m| m.event_indicators.len())
    );
    if me.is_some() {
        // the same capabilities as co-simulation where they apply; fmi2CompletedIntegratorStep
        // arms the guards that entered a mode at zero (see the model)
        let _ = writeln!(
            o,
            "  <ModelExchange modelIdentifier=\"{}\" needsExecutionTool=\"false\" completedIntegratorStepNotNeeded=\"false\" canBeInstantiatedOnlyOncePerProcess=\"false\" canNotUseMemoryManagementFunctions=\"true\" canGetAndSetFMUstate=\"true\" canSerializeFMUstate=\"true\" providesDirectionalDerivative=\"false\"/>",
            escape(info.model_identifier)
        );
    }
    let _ = writeln!(
        o,
        "  <CoSimulation modelIdentifier=\"{}\" needsExecutionTool=\"false\" canHandleVariableCommunicationStepSize=\"true\" canInterpolateInputs=\"false\" maxOutputDerivativeOrder=\"0\" canRunAsynchronuously=\"false\" canBeInstantiatedOnlyOncePerProcess=\"false\" canNotUseMemoryManagementFunctions=\"true\" canGetAndSetFMUstate=\"true\" canSerializeFMUstate=\"true\" providesDirectionalDerivative=\"false\"/>",
        escape(info.model_identifier)
    );
    o.push_str("  <UnitDefinitions>\n");
    for u in &info.units {
        let _ = write!(o, "    <Unit name=\"{}\">\n      <BaseUnit", escape(u.name));
        for (k, e) in [("kg", u.kg), ("m", u.m), ("s", u.s), ("rad", u.rad)] {
            if e != 0 {
                let _ = write!(o, " {k}=\"{e}\"");
            }
        }
        o.push_str("/>\n    </Unit>\n");
    }
    o.push_str("  </UnitDefinitions>\n  <LogCategories>\n");
    for (name, description) in all_categories(M::LOG_CATEGORIES) {
        let _ = writeln!(o, "    <Category name=\"{}\" description=\"{}\"/>", escape(name), escape(description));
    }
    o.push_str("  </LogCategories>\n");
    let d = &info.default_experiment;
    let _ = writeln!(
        o,
        "  <DefaultExperiment startTime=\"{}\" stopTime=\"{}\" tolerance=\"{}\" stepSize=\"{}\"/>",
        real(d.start_time)?,
        real(d.stop_time)?,
        real(d.tolerance)?,
        real(d.step_size)?
    );
    o.push_str("  <ModelVariables>\n");
    for v in vars {
        scalar_variable(&mut o, v, vars)?;
    }
    o.push_str("  </ModelVariables>\n  <ModelStructure>\n");
    let (outputs, initial) = structure_indices(vars);
    let derivatives = derivative_indices(vars);
    let step: fn(&Variable) -> Option<&Vec<u32>> = |v| v.dependencies.as_ref();
    let init: fn(&Variable) -> Option<&Vec<u32>> = |v| v.initial_dependencies.as_ref();
    for (tag, list, deps) in
        [("Outputs", &outputs, step), ("Derivatives", &derivatives, step), ("InitialUnknowns", &initial, init)]
    {
        if list.is_empty() {
            continue;
        }
        let _ = writeln!(o, "    <{tag}>");
        for &i in list {
            let d =
                dependencies_attribute(vars, deps(&vars[i - 1])).map_err(|e| format!("{}: {e}", vars[i - 1].name))?;
            let _ = writeln!(o, "      <Unknown index=\"{i}\"{d}/>");
        }
        let _ = writeln!(o, "    </{tag}>");
    }
    o.push_str("  </ModelStructure>\n</fmiModelDescription>\n");
    Ok(o)
}

/// `modelDescription.xml` of `M`.
///
/// # Panics
/// If the table holds a non-finite number or an undefined unit (a
/// programming error of the model, caught by its tests and by `cargo xtask
/// fmu`; never called through the C ABI).
pub fn model_description<M: CoSimModel>() -> String {
    try_model_description::<M>().unwrap_or_else(|e| panic!("cannot write modelDescription.xml: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dependencies_are_ascending_indices_of_the_value_references() {
        let vars = [
            Variable::real_input("u", 0.0, None, "an input").with_vr(7),
            Variable::real_input("w", 0.0, None, "an input").with_vr(3),
            Variable::real_output("y", None, "an output").with_vr(1),
        ];
        assert_eq!(dependencies_attribute(&vars, None).unwrap(), "", "absent: every known");
        assert_eq!(dependencies_attribute(&vars, Some(&vec![])).unwrap(), " dependencies=\"\"", "empty: none");
        assert_eq!(dependencies_attribute(&vars, Some(&vec![3, 7])).unwrap(), " dependencies=\"1 2\"");
        assert!(dependencies_attribute(&vars, Some(&vec![9])).is_err());
    }
}
