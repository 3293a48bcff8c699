//! Generated documentation of an FMU: `documentation/index.html` and a
//! Markdown table of the same variables, both from the variable table.

#![warn(missing_docs)]

use crate::model::CoSimModel;
use crate::vars::{Start, Variable};
use crate::xml::{causality_name, variability_name};
use std::fmt::Write;

fn html(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

fn md(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

/// A start value as documentation text (empty if there is none).
pub fn start_doc(v: &Variable) -> String {
    match &v.start {
        None => String::new(),
        Some(Start::Real(x)) => format!("{x:?}"),
        Some(Start::Integer(i)) => i.to_string(),
        Some(Start::Boolean(b)) => b.to_string(),
        Some(Start::String(s)) => format!("\"{s}\""),
    }
}

fn range_doc(v: &Variable) -> String {
    match (v.min, v.max) {
        (None, None) => String::new(),
        (Some(a), None) => format!(">= {a}"),
        (None, Some(b)) => format!("<= {b}"),
        (Some(a), Some(b)) => format!("[{a}, {b}]"),
    }
}

const COLUMNS: [&str; 9] = ["Name", "VR", "Causality", "Variability", "Type", "Start", "Unit", "Range", "Description"];

fn row(v: &Variable) -> [String; 9] {
    [
        v.name.clone(),
        v.vr.to_string(),
        causality_name(v.causality).to_string(),
        variability_name(v.variability).to_string(),
        v.ty.name().to_string(),
        start_doc(v),
        v.unit.unwrap_or("").to_string(),
        range_doc(v),
        v.description.clone(),
    ]
}

/// `documentation/index.html`: the model description, the co-simulation
/// capabilities and a table of every variable.
pub fn documentation_html<M: CoSimModel>() -> String {
    let info = M::info();
    let mut o = String::new();
    let title = html(info.model_name);
    let _ = write!(
        o,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{title}</title>\n\
         <style>body{{font-family:sans-serif;max-width:72em;margin:auto}}table{{border-collapse:collapse}}\
         td,th{{border:1px solid #ccc;padding:2px 6px;text-align:left;vertical-align:top}}</style>\n</head>\n<body>\n"
    );
    let _ = writeln!(o, "<h1>{title}</h1>\n<p>{}</p>", html(info.description));
    let _ = writeln!(
        o,
        "<p>FMI 2.0 Co-Simulation{}, model identifier <code>{}</code>, GUID <code>{}</code>, version {}, by {}.</p>",
        if M::model_exchange().is_some() { " and Model Exchange" } else { "" },
        html(info.model_identifier),
        html(info.guid),
        html(info.version),
        html(info.author)
    );
    let d = &info.default_experiment;
    let _ = writeln!(
        o,
        "<p>Default experiment: {} s to {} s, communication step {} s, tolerance {}.</p>",
        d.start_time, d.stop_time, d.step_size, d.tolerance
    );
    o.push_str(
        "<p>Capabilities: variable communication step size, get/set and serialisation of the FMU state. \
         No input interpolation, output derivatives, directional derivatives or asynchronous steps. \
         When the model ends the simulation (a terminal event inside a step), <code>fmi2DoStep</code> returns \
         <code>fmi2Discard</code>, <code>fmi2GetBooleanStatus(fmi2Terminated)</code> is true and \
         <code>fmi2GetRealStatus(fmi2LastSuccessfulTime)</code> gives the time of the event.</p>\n",
    );
    let _ = writeln!(
        o,
        "<h2>Variables</h2>\n<table>\n<tr>{}</tr>",
        COLUMNS.iter().map(|c| format!("<th>{c}</th>")).collect::<String>()
    );
    for v in M::variables().iter() {
        let cells: String = row(v).iter().map(|c| format!("<td>{}</td>", html(c))).collect();
        let _ = writeln!(o, "<tr>{cells}</tr>");
    }
    o.push_str("</table>\n");
    if let Some(me) = M::model_exchange() {
        let states: Vec<String> = M::variables()
            .derivatives()
            .iter()
            .filter_map(|&(d, x)| Some((M::variables().by_vr(d)?, M::variables().by_vr(x)?)))
            .map(|(d, x)| format!("<code>{}</code> (<code>der</code> = <code>{}</code>)", html(&x.name), html(&d.name)))
            .collect();
        let _ = writeln!(
            o,
            "<h2>Model Exchange</h2>\n<p>Continuous states, in order: {}. The instance needs \
             <code>fmi2CompletedIntegratorStep</code>.</p>\n<h3>Event indicators</h3>\n<ol start=\"0\">",
            states.join(", ")
        );
        for (n, d) in &me.event_indicators {
            let _ = writeln!(o, "<li><code>{}</code>: {}</li>", html(n), html(d));
        }
        o.push_str("</ol>\n");
    }
    o.push_str("<h2>Log categories</h2>\n<ul>\n");
    for (n, d) in crate::logging::all_categories(M::LOG_CATEGORIES) {
        let _ = writeln!(o, "<li><code>{}</code>: {}</li>", html(n), html(d));
    }
    o.push_str("</ul>\n</body>\n</html>\n");
    o
}

/// The variable table as Markdown (for the project documentation).
pub fn variables_markdown<M: CoSimModel>() -> String {
    let mut o = String::new();
    let _ = writeln!(o, "| {} |", COLUMNS.join(" | "));
    let _ = writeln!(o, "|{}", "---|".repeat(COLUMNS.len()));
    for v in M::variables().iter() {
        let cells: Vec<String> = row(v).iter().map(|c| md(c)).collect();
        let _ = writeln!(o, "| {} |", cells.join(" | "));
    }
    o
}
