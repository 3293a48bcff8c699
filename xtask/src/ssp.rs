//! `target/fmu/biped_walk.ssp`: the plant and the controller as one SSP 1.0
//! system (`SystemStructure.ssd` and the two FMUs under `resources/`).
//!
//! Everything in the SSD comes from the FMUs' variable tables:
//!
//! * every input and output (Real, Integer, Boolean) of a component is one of
//!   its connectors, in table order, with its type and unit;
//! * an output of one component is connected to the input of the same name
//!   (and type) of another; the connections are listed component by
//!   component, the plant's outputs first, as the Rust master makes them;
//! * an input that no output feeds (the plant's disturbances `d[i]`) is
//!   connected from an input connector of the system named after it without
//!   brackets (`d_1`; `<component>_<name>` if two components have it), so that
//!   every component input has a connection. (This keeps fmpy 0.3.32 away from
//!   a bug: its `get_connections` gives an input without a connection the
//!   source of the input before it. OMSimulator reads a system connector
//!   named `d[1]` as an element's and refuses the connection.)
//! * `Units` holds the units the connectors use, with their SI exponents;
//! * `DefaultExperiment` is the plant's, and the master algorithm (SSP 1.0
//!   has no element for it) is in the system's one `ssd:Annotations`, as two
//!   vendor annotations: first OMSimulator's (`type="org.openmodelica"`,
//!   `oms:FixedStepMaster` with the step; OMSimulator reads only the first
//!   annotation and takes the kind of the system from it), then ours,
//!   `<biped:Master algorithm="gauss-seidel" stepSize="0.001" order="plant controller"/>`.

use fmi::vars::{Causality, ModelInfo, UnitDef, VarType, Variable};
use fmi::xml::{escape, real};
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

/// Namespace of the SSD.
pub const SSD_NS: &str = "http://ssp-standard.org/SSP1/SystemStructureDescription";
/// Namespace of the SSP common types.
pub const SSC_NS: &str = "http://ssp-standard.org/SSP1/SystemStructureCommon";
/// Namespace and annotation type of the master-algorithm annotation.
pub const MASTER_NS: &str = "urn:biped-cosim:ssp:master";
/// `type` of the annotation that carries the master algorithm.
pub const MASTER_ANNOTATION: &str = "org.biped-cosim.master";
/// Namespace of OMSimulator's annotations.
pub const OMS_NS: &str = "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd";
/// `type` of OMSimulator's annotation.
pub const OMS_ANNOTATION: &str = "org.openmodelica";

/// The name of a system connector for `name`: every character but a letter, digit or `_` made `_`,
/// trailing ones dropped (`d[1]` -> `d_1`, `plant.d[1]` -> `plant_d_1`).
pub fn system_connector_name(name: &str) -> String {
    let s: String = name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '_' { c } else { '_' }).collect();
    s.trim_end_matches('_').to_string()
}

/// One component of the system: an FMU stored at `source` inside the SSP.
pub struct Component<'a> {
    /// Element name (`plant`, `controller`).
    pub name: &'a str,
    /// Path of the FMU inside the SSP (`resources/<id>.fmu`).
    pub source: String,
    /// The FMU's model information.
    pub info: ModelInfo,
    /// Its variable table.
    pub vars: &'a [Variable],
}

/// One connection output -> input. An empty `start_element` is the system itself.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Connection {
    pub start_element: String,
    pub start_connector: String,
    pub end_element: String,
    pub end_connector: String,
    pub ty: VarType,
}

fn is_port(v: &Variable) -> bool {
    matches!(v.causality, Causality::Input | Causality::Output) && v.ty != VarType::String
}

/// Every output of a component connected to the input of the same name and
/// type of another, by component (in the order given), then by output (in
/// table order); then each input nothing feeds, from the system's input
/// connector of that name. An output whose name is an input of different
/// type is an error.
pub fn connections(components: &[Component]) -> Result<Vec<Connection>, String> {
    let mut out: Vec<Connection> = Vec::new();
    for a in components {
        for v in a.vars.iter().filter(|v| v.causality == Causality::Output && is_port(v)) {
            for b in components.iter().filter(|b| b.name != a.name) {
                let Some(d) = b.vars.iter().find(|d| d.name == v.name && d.causality == Causality::Input) else {
                    continue;
                };
                if d.ty != v.ty {
                    return Err(format!(
                        "{}.{} is {} but {}.{} is {}",
                        a.name,
                        v.name,
                        v.ty.name(),
                        b.name,
                        d.name,
                        d.ty.name()
                    ));
                }
                out.push(Connection {
                    start_element: a.name.into(),
                    start_connector: v.name.clone(),
                    end_element: b.name.into(),
                    end_connector: d.name.clone(),
                    ty: v.ty,
                });
            }
        }
    }
    let mut external = Vec::new();
    for b in components {
        for d in b.vars.iter().filter(|d| d.causality == Causality::Input && is_port(d)) {
            if out.iter().any(|k| k.end_element == b.name && k.end_connector == d.name) {
                continue;
            }
            let shared = components
                .iter()
                .filter(|c| c.vars.iter().any(|v| v.name == d.name && v.causality == Causality::Input))
                .count()
                > 1;
            let name = system_connector_name(&if shared { format!("{}_{}", b.name, d.name) } else { d.name.clone() });
            if external.iter().any(|k: &Connection| k.start_connector == name) {
                return Err(format!("{}.{}: a second system connector named {name}", b.name, d.name));
            }
            external.push(Connection {
                start_element: String::new(),
                start_connector: name,
                end_element: b.name.into(),
                end_connector: d.name.clone(),
                ty: d.ty,
            });
        }
    }
    out.extend(external);
    Ok(out)
}

/// `<ssc:Real unit="..."/>` (or the bare type) of a variable, recording the unit used.
fn type_xml<'a>(c: &'a Component, v: &Variable, used: &mut Vec<&'a UnitDef>) -> Result<String, String> {
    Ok(match v.unit {
        Some(u) if v.ty == VarType::Real => {
            let def = c
                .info
                .units
                .iter()
                .find(|d| d.name == u)
                .ok_or_else(|| format!("{}.{}: unit {u} not defined", c.name, v.name))?;
            if !used.iter().any(|d| d.name == u) {
                used.push(def);
            }
            format!("<ssc:Real unit=\"{}\"/>", escape(u))
        }
        _ => format!("<ssc:{}/>", v.ty.name()),
    })
}

fn unit_xml(s: &mut String, u: &UnitDef) {
    let _ = write!(s, "    <ssc:Unit name=\"{}\">\n      <ssc:BaseUnit", escape(u.name));
    for (k, e) in [("kg", u.kg), ("m", u.m), ("s", u.s), ("rad", u.rad)] {
        if e != 0 {
            let _ = write!(s, " {k}=\"{e}\"");
        }
    }
    s.push_str("/>\n    </ssc:Unit>\n");
}

/// `SystemStructure.ssd` of the system `name` with the master's fixed `step` (and `tolerance`, for
/// OMSimulator's annotation).
pub fn ssd(name: &str, components: &[Component], step: f64, tolerance: f64) -> Result<String, String> {
    let conns = connections(components)?;
    let mut s = String::new();
    s.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let _ = writeln!(
        s,
        "<ssd:SystemStructureDescription xmlns:ssd=\"{SSD_NS}\" xmlns:ssc=\"{SSC_NS}\" version=\"1.0\" name=\"{n}\" generationTool=\"cargo xtask fmu ({tool})\">",
        n = escape(name),
        tool = escape(fmi::xml::GENERATION_TOOL)
    );
    let order: Vec<&str> = components.iter().map(|c| c.name).collect();
    let _ = writeln!(
        s,
        "  <ssd:System name=\"{n}\" description=\"{d}\">",
        n = escape(name),
        d = escape(&format!(
            "{} connected by name; Gauss-Seidel at a fixed step in the order {}",
            order.join(" and "),
            order.join(", ")
        ))
    );
    let mut used_units: Vec<&UnitDef> = Vec::new();
    let external: Vec<&Connection> = conns.iter().filter(|k| k.start_element.is_empty()).collect();
    if !external.is_empty() {
        s.push_str("    <ssd:Connectors>\n");
        for k in &external {
            let c = components.iter().find(|c| c.name == k.end_element).expect("component");
            let v = c.vars.iter().find(|v| v.name == k.end_connector).expect("input");
            let ty = type_xml(c, v, &mut used_units)?;
            let _ = writeln!(
                s,
                "      <ssd:Connector name=\"{}\" kind=\"input\" description=\"{}\">{ty}</ssd:Connector>",
                escape(&k.start_connector),
                escape(&format!("to {}.{}: {}", c.name, v.name, v.description))
            );
        }
        s.push_str("    </ssd:Connectors>\n");
    }
    s.push_str("    <ssd:Elements>\n");
    for c in components {
        let _ = writeln!(
            s,
            "      <ssd:Component name=\"{}\" type=\"application/x-fmu-sharedlibrary\" source=\"{}\" description=\"{}\">",
            escape(c.name),
            escape(&c.source),
            escape(c.info.description)
        );
        s.push_str("        <ssd:Connectors>\n");
        for v in c.vars.iter().filter(|v| is_port(v)) {
            let kind = if v.causality == Causality::Input { "input" } else { "output" };
            let ty = type_xml(c, v, &mut used_units)?;
            let _ = writeln!(
                s,
                "          <ssd:Connector name=\"{}\" kind=\"{kind}\" description=\"{}\">{ty}</ssd:Connector>",
                escape(&v.name),
                escape(&v.description)
            );
        }
        s.push_str("        </ssd:Connectors>\n      </ssd:Component>\n");
    }
    s.push_str("    </ssd:Elements>\n    <ssd:Connections>\n");
    for k in &conns {
        let start = if k.start_element.is_empty() {
            String::new()
        } else {
            format!("startElement=\"{}\" ", escape(&k.start_element))
        };
        let _ = writeln!(
            s,
            "      <ssd:Connection {start}startConnector=\"{}\" endElement=\"{}\" endConnector=\"{}\"/>",
            escape(&k.start_connector),
            escape(&k.end_element),
            escape(&k.end_connector)
        );
    }
    s.push_str("    </ssd:Connections>\n");
    let (step, tolerance) = (real(step)?, real(tolerance)?);
    let _ = writeln!(
        s,
        "    <ssd:Annotations>\n      <ssc:Annotation type=\"{OMS_ANNOTATION}\">\n        <oms:Annotations xmlns:oms=\"{OMS_NS}\"><oms:SimulationInformation><oms:FixedStepMaster description=\"oms-ma\" stepSize=\"{step}\" absoluteTolerance=\"{tolerance}\" relativeTolerance=\"{tolerance}\"/></oms:SimulationInformation></oms:Annotations>\n      </ssc:Annotation>"
    );
    let _ = writeln!(
        s,
        "      <ssc:Annotation type=\"{MASTER_ANNOTATION}\">\n        <biped:Master xmlns:biped=\"{MASTER_NS}\" algorithm=\"gauss-seidel\" stepSize=\"{step}\" order=\"{}\"/>\n      </ssc:Annotation>\n    </ssd:Annotations>",
        escape(&order.join(" "))
    );
    s.push_str("  </ssd:System>\n");
    if !used_units.is_empty() {
        s.push_str("  <ssd:Units>\n");
        for u in &used_units {
            unit_xml(&mut s, u);
        }
        s.push_str("  </ssd:Units>\n");
    }
    let de = &components.first().ok_or("no component")?.info.default_experiment;
    let _ = writeln!(
        s,
        "  <ssd:DefaultExperiment startTime=\"{}\" stopTime=\"{}\"/>",
        real(de.start_time)?,
        real(de.stop_time)?
    );
    s.push_str("</ssd:SystemStructureDescription>\n");
    Ok(s)
}

/// Writes the SSP archive: `SystemStructure.ssd` and each `(path inside, file)`.
pub fn pack(out: &Path, ssd: &str, files: &[(String, &Path)]) -> Result<(), String> {
    use zip::write::SimpleFileOptions;
    let file = std::fs::File::create(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let mut z = zip::ZipWriter::new(file);
    let opts =
        SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated).unix_permissions(0o644);
    let e = |e: zip::result::ZipError| format!("{}: {e}", out.display());
    let io = |e: std::io::Error| format!("{}: {e}", out.display());
    z.start_file("SystemStructure.ssd", opts).map_err(e)?;
    z.write_all(ssd.as_bytes()).map_err(io)?;
    z.add_directory("resources/", opts).map_err(e)?;
    for (name, path) in files {
        let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
        // The FMUs are zip files already: store them.
        z.start_file(name.as_str(), opts.compression_method(zip::CompressionMethod::Stored)).map_err(e)?;
        z.write_all(&bytes).map_err(io)?;
    }
    z.finish().map_err(e)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use fmi::vars::{DefaultExperiment, Variable};

    fn info(d: &'static str) -> ModelInfo {
        ModelInfo {
            model_name: d,
            model_identifier: d,
            guid: "{00000000-0000-0000-0000-000000000000}",
            description: d,
            version: "0",
            author: "",
            units: fmi::vars::si_units(),
            default_experiment: DefaultExperiment { start_time: 0.0, stop_time: 2.0, tolerance: 1e-6, step_size: 1e-3 },
            needs_resources: false,
        }
    }

    #[test]
    fn connects_outputs_to_inputs_of_the_same_name_and_refuses_a_type_clash() {
        let a = vec![
            Variable::real_output("x", Some("rad"), "x").with_vr(0),
            Variable::integer_output("n", "n").with_vr(1),
            Variable::real_output("unused", None, "not an input anywhere").with_vr(2),
            Variable::real_input("u", 0.0, None, "u").with_vr(3),
            Variable::real_parameter("p", 1.0, None, "a parameter is no connector").with_vr(4),
        ];
        let b = vec![
            Variable::real_input("x", 0.0, Some("rad"), "x").with_vr(10),
            Variable::integer_input("n", 0, "n").with_vr(11),
            Variable::real_output("u", None, "u").with_vr(12),
        ];
        let comps = [
            Component { name: "a", source: "resources/a.fmu".into(), info: info("a"), vars: &a },
            Component { name: "b", source: "resources/b.fmu".into(), info: info("b"), vars: &b },
        ];
        let c = connections(&comps).unwrap();
        let names: Vec<_> = c
            .iter()
            .map(|k| format!("{}.{}->{}.{}", k.start_element, k.start_connector, k.end_element, k.end_connector))
            .collect();
        assert_eq!(names, ["a.x->b.x", "a.n->b.n", "b.u->a.u"]);
        // an input nothing feeds comes from the system
        let b2 = vec![
            Variable::real_input("x", 0.0, Some("rad"), "x").with_vr(10),
            Variable::real_input("w", 0.0, None, "w").with_vr(13),
        ];
        let comps2 = [
            Component { name: "a", source: "resources/a.fmu".into(), info: info("a"), vars: &a },
            Component { name: "b", source: "resources/b.fmu".into(), info: info("b"), vars: &b2 },
        ];
        let c2 = connections(&comps2).unwrap();
        let names2: Vec<_> = c2
            .iter()
            .map(|k| format!("{}.{}->{}.{}", k.start_element, k.start_connector, k.end_element, k.end_connector))
            .collect();
        assert_eq!(names2, ["a.x->b.x", ".u->a.u", ".w->b.w"]);
        let text2 = ssd("s", &comps2, 1e-3, 1e-6).unwrap();
        assert!(
            text2.contains("<ssd:Connection startConnector=\"w\" endElement=\"b\" endConnector=\"w\"/>"),
            "{text2}"
        );
        assert!(text2.contains("    <ssd:Connectors>\n      <ssd:Connector name=\"u\" kind=\"input\""), "{text2}");
        let text = ssd("s", &comps, 1e-3, 1e-6).unwrap();
        assert!(text.contains("<ssd:Connector name=\"unused\" kind=\"output\""));
        assert!(!text.contains("name=\"p\""));
        assert!(text.contains("<ssc:Unit name=\"rad\">\n      <ssc:BaseUnit rad=\"1\"/>"));
        assert!(text.contains("stepSize=\"0.001\" order=\"a b\""));
        // one Annotations element, OMSimulator's annotation first, with the step
        assert_eq!(text.matches("<ssd:Annotations>").count(), 1);
        let oms = text.find("<ssc:Annotation type=\"org.openmodelica\">").unwrap();
        assert!(oms < text.find("<ssc:Annotation type=\"org.biped-cosim.master\">").unwrap());
        assert!(text[oms..]
            .contains("<oms:FixedStepMaster description=\"oms-ma\" stepSize=\"0.001\" absoluteTolerance=\"1e-6\""));
        // system connectors are named without brackets, after the component where two share a name
        assert_eq!(system_connector_name("d[1]"), "d_1");
        let (c, d) = (vec![Variable::real_input("d[1]", 0.0, None, "d").with_vr(0)], info("c"));
        let shared = [
            Component { name: "a", source: "a".into(), info: d.clone(), vars: &c },
            Component { name: "b", source: "b".into(), info: d, vars: &c },
        ];
        let starts: Vec<_> = connections(&shared).unwrap().into_iter().map(|k| k.start_connector).collect();
        assert_eq!(starts, ["a_d_1", "b_d_1"]);
        let two = vec![
            Variable::real_input("d[1]", 0.0, None, "d").with_vr(0),
            Variable::real_input("d_1", 0.0, None, "d").with_vr(1),
        ];
        let comps3 = [Component { name: "a", source: "a".into(), info: info("a"), vars: &two }];
        assert!(connections(&comps3).unwrap_err().contains("a second system connector named d_1"));
        let clash = vec![Variable::integer_input("x", 0, "x").with_vr(20)];
        let comps = [
            Component { name: "a", source: "a".into(), info: info("a"), vars: &a },
            Component { name: "c", source: "c".into(), info: info("c"), vars: &clash },
        ];
        assert!(connections(&comps).unwrap_err().contains("a.x is Real but c.x is Integer"));
    }
}
