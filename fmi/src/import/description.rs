//! `modelDescription.xml`: the parts a master needs, and their parser.

use super::ImportError;
use crate::vars::{Causality, Initial, VarType, Variability};

/// `CoSimulation` element.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CoSimulation {
    /// `modelIdentifier`: name of the shared library.
    pub model_identifier: String,
    /// Every other attribute, as written (e.g. `canGetAndSetFMUstate` → `true`).
    pub flags: Vec<(String, String)>,
}

impl CoSimulation {
    /// A boolean capability (absent means false).
    pub fn flag(&self, name: &str) -> bool {
        self.flags.iter().any(|(k, v)| k == name && (v == "true" || v == "1"))
    }
}

/// A `ScalarVariable`.
#[derive(Debug, Clone, PartialEq)]
pub struct ScalarVariable {
    /// `name`.
    pub name: String,
    /// `valueReference`.
    pub vr: u32,
    /// Type element (`Enumeration` reads as Integer).
    pub ty: VarType,
    /// `causality` (default local).
    pub causality: Causality,
    /// `variability` (default continuous).
    pub variability: Variability,
    /// `initial`, if written.
    pub initial: Option<Initial>,
    /// `start` as written.
    pub start: Option<String>,
    /// `unit`.
    pub unit: Option<String>,
    /// `min` as written.
    pub min: Option<String>,
    /// `max` as written.
    pub max: Option<String>,
    /// `description`.
    pub description: String,
}

/// An `Unknown` of `ModelStructure/Outputs` or `InitialUnknowns`.
#[derive(Debug, Clone, PartialEq)]
pub struct Unknown {
    /// `index`: 1-based position in `ModelVariables`.
    pub index: usize,
    /// `dependencies` (1-based indices), `None` where the attribute is absent (every known).
    pub dependencies: Option<Vec<usize>>,
}

/// The parts of `modelDescription.xml` a master needs.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ModelDescription {
    /// `fmiVersion`.
    pub fmi_version: String,
    /// `modelName`.
    pub model_name: String,
    /// `guid`.
    pub guid: String,
    /// `description`.
    pub description: String,
    /// `generationTool`.
    pub generation_tool: String,
    /// `CoSimulation`, if present.
    pub co_simulation: Option<CoSimulation>,
    /// `ModelVariables`, in document order.
    pub variables: Vec<ScalarVariable>,
    /// `ModelStructure/Outputs`.
    pub outputs: Vec<Unknown>,
    /// `ModelStructure/InitialUnknowns`.
    pub initial_unknowns: Vec<Unknown>,
    /// `LogCategories` names.
    pub log_categories: Vec<String>,
    /// `UnitDefinitions` names.
    pub units: Vec<String>,
    /// `DefaultExperiment` attributes as written.
    pub default_experiment: Vec<(String, String)>,
}

impl ModelDescription {
    /// The variable called `name`.
    pub fn variable(&self, name: &str) -> Option<&ScalarVariable> {
        self.variables.iter().find(|v| v.name == name)
    }

    /// Value reference of the variable called `name`.
    pub fn vr(&self, name: &str) -> Option<u32> {
        self.variable(name).map(|v| v.vr)
    }

    /// `modelIdentifier` of the CoSimulation element.
    pub fn model_identifier(&self) -> Option<&str> {
        self.co_simulation.as_ref().map(|c| c.model_identifier.as_str())
    }
}

fn parse_causality(s: &str) -> Result<Causality, String> {
    Ok(match s {
        "parameter" => Causality::Parameter,
        "calculatedParameter" => Causality::CalculatedParameter,
        "input" => Causality::Input,
        "output" => Causality::Output,
        "local" => Causality::Local,
        "independent" => Causality::Independent,
        o => return Err(format!("unknown causality \"{o}\"")),
    })
}

fn parse_variability(s: &str) -> Result<Variability, String> {
    Ok(match s {
        "constant" => Variability::Constant,
        "fixed" => Variability::Fixed,
        "tunable" => Variability::Tunable,
        "discrete" => Variability::Discrete,
        "continuous" => Variability::Continuous,
        o => return Err(format!("unknown variability \"{o}\"")),
    })
}

fn parse_initial(s: &str) -> Result<Initial, String> {
    Ok(match s {
        "exact" => Initial::Exact,
        "approx" => Initial::Approx,
        "calculated" => Initial::Calculated,
        o => return Err(format!("unknown initial \"{o}\"")),
    })
}

fn attributes(e: &quick_xml::events::BytesStart<'_>) -> Result<Vec<(String, String)>, ImportError> {
    let mut v = Vec::new();
    for a in e.attributes() {
        let a = a.map_err(|e| ImportError::Xml(e.to_string()))?;
        let key = String::from_utf8_lossy(a.key.as_ref()).into_owned();
        let value = a.unescape_value().map_err(|e| ImportError::Xml(e.to_string()))?.into_owned();
        v.push((key, value));
    }
    Ok(v)
}

fn get<'a>(attrs: &'a [(String, String)], key: &str) -> Option<&'a str> {
    attrs.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str())
}

/// Parses `modelDescription.xml`.
pub fn parse_model_description(xml: &str) -> Result<ModelDescription, ImportError> {
    use quick_xml::events::Event;
    let mut reader = quick_xml::Reader::from_str(xml);
    reader.config_mut().trim_text(true);
    let mut md = ModelDescription::default();
    let mut current: Option<ScalarVariable> = None;
    let mut section = String::new();
    let mut seen_root = false;
    let invalid = ImportError::Xml;
    loop {
        let ev =
            reader.read_event().map_err(|e| ImportError::Xml(format!("at byte {}: {e}", reader.buffer_position())))?;
        let (e, empty) = match &ev {
            Event::Start(e) => (e.clone(), false),
            Event::Empty(e) => (e.clone(), true),
            Event::End(e) => {
                match e.name().as_ref() {
                    b"ScalarVariable" => {
                        if let Some(v) = current.take() {
                            md.variables.push(v);
                        }
                    }
                    b"Outputs" | b"InitialUnknowns" | b"Derivatives" => section.clear(),
                    _ => {}
                }
                continue;
            }
            Event::Eof => break,
            _ => continue,
        };
        let name = String::from_utf8_lossy(e.name().as_ref()).into_owned();
        let attrs = attributes(&e)?;
        match name.as_str() {
            "fmiModelDescription" => {
                seen_root = true;
                md.fmi_version = get(&attrs, "fmiVersion").unwrap_or_default().to_string();
                md.model_name = get(&attrs, "modelName").unwrap_or_default().to_string();
                md.guid = get(&attrs, "guid").unwrap_or_default().to_string();
                md.description = get(&attrs, "description").unwrap_or_default().to_string();
                md.generation_tool = get(&attrs, "generationTool").unwrap_or_default().to_string();
            }
            "CoSimulation" => {
                let id = get(&attrs, "modelIdentifier")
                    .ok_or_else(|| invalid("CoSimulation without modelIdentifier".into()))?
                    .to_string();
                let flags = attrs.into_iter().filter(|(k, _)| k != "modelIdentifier").collect();
                md.co_simulation = Some(CoSimulation { model_identifier: id, flags });
            }
            "Unit" => md.units.push(get(&attrs, "name").unwrap_or_default().to_string()),
            "Category" => md.log_categories.push(get(&attrs, "name").unwrap_or_default().to_string()),
            "DefaultExperiment" => md.default_experiment = attrs,
            "ScalarVariable" => {
                let vname =
                    get(&attrs, "name").ok_or_else(|| invalid("ScalarVariable without name".into()))?.to_string();
                let vr = get(&attrs, "valueReference")
                    .and_then(|s| s.parse::<u32>().ok())
                    .ok_or_else(|| invalid(format!("{vname}: missing or invalid valueReference")))?;
                let v = ScalarVariable {
                    causality: parse_causality(get(&attrs, "causality").unwrap_or("local"))
                        .map_err(|m| invalid(format!("{vname}: {m}")))?,
                    variability: parse_variability(get(&attrs, "variability").unwrap_or("continuous"))
                        .map_err(|m| invalid(format!("{vname}: {m}")))?,
                    initial: get(&attrs, "initial")
                        .map(parse_initial)
                        .transpose()
                        .map_err(|m| invalid(format!("{vname}: {m}")))?,
                    description: get(&attrs, "description").unwrap_or_default().to_string(),
                    name: vname,
                    vr,
                    ty: VarType::Real,
                    start: None,
                    unit: None,
                    min: None,
                    max: None,
                };
                if empty {
                    return Err(invalid(format!("{}: ScalarVariable without a type element", v.name)));
                }
                current = Some(v);
            }
            "Real" | "Integer" | "Boolean" | "String" | "Enumeration" => {
                if let Some(v) = current.as_mut() {
                    v.ty = match name.as_str() {
                        "Real" => VarType::Real,
                        "Boolean" => VarType::Boolean,
                        "String" => VarType::String,
                        _ => VarType::Integer,
                    };
                    v.start = get(&attrs, "start").map(str::to_string);
                    v.unit = get(&attrs, "unit").map(str::to_string);
                    v.min = get(&attrs, "min").map(str::to_string);
                    v.max = get(&attrs, "max").map(str::to_string);
                }
            }
            "Outputs" | "InitialUnknowns" | "Derivatives" if !empty => section = name.clone(),
            "Unknown" => {
                let i = get(&attrs, "index")
                    .and_then(|s| s.parse::<usize>().ok())
                    .ok_or_else(|| invalid("Unknown without a valid index".into()))?;
                let dependencies = get(&attrs, "dependencies")
                    .map(|d| d.split_whitespace().map(str::parse::<usize>).collect::<Result<Vec<_>, _>>())
                    .transpose()
                    .map_err(|e| invalid(format!("Unknown {i}: dependencies: {e}")))?;
                let u = Unknown { index: i, dependencies };
                match section.as_str() {
                    "Outputs" => md.outputs.push(u),
                    "InitialUnknowns" => md.initial_unknowns.push(u),
                    _ => {}
                }
            }
            _ => {}
        }
    }
    if !seen_root {
        return Err(invalid("no fmiModelDescription element".into()));
    }
    Ok(md)
}
