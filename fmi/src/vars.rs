//! The variable table: the single source of truth for one FMU's variables.
//!
//! The same table gives the value references the code dispatches on, the
//! `ModelVariables` / `ModelStructure` of `modelDescription.xml` and the
//! generated documentation page.

/// FMI 2.0 base type of a variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum VarType {
    Real,
    Integer,
    Boolean,
    String,
}

impl VarType {
    /// The type's element name in modelDescription.xml (`Real`, `Integer`, `Boolean`, `String`).
    pub fn name(self) -> &'static str {
        match self {
            VarType::Real => "Real",
            VarType::Integer => "Integer",
            VarType::Boolean => "Boolean",
            VarType::String => "String",
        }
    }
}

/// FMI 2.0 causality.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    Parameter,
    CalculatedParameter,
    Input,
    Output,
    Local,
    Independent,
}

/// FMI 2.0 variability.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variability {
    Constant,
    Fixed,
    Tunable,
    Discrete,
    Continuous,
}

/// FMI 2.0 `initial` attribute.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Initial {
    Exact,
    Approx,
    Calculated,
}

/// A start value; its variant must agree with the variable's [`VarType`].
#[derive(Debug, Clone, PartialEq)]
pub enum Start {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(String),
}

/// One model variable.
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    /// Structured name, e.g. `q[1]` (`variableNamingConvention="structured"`).
    pub name: String,
    /// Value reference, unique within the variables of the same [`VarType`]
    /// (this crate keeps them unique across all types). The constructors leave it 0: a
    /// [`TableBuilder`] numbers the variables by position, [`Variable::with_vr`] sets one.
    pub vr: u32,
    pub ty: VarType,
    pub causality: Causality,
    pub variability: Variability,
    /// `None` where the standard forbids the attribute (inputs, independent).
    pub initial: Option<Initial>,
    /// `None` only where the standard forbids a start value (`initial="calculated"`).
    pub start: Option<Start>,
    /// Unit name; must be one of [`ModelInfo::units`] (Real only).
    pub unit: Option<&'static str>,
    pub min: Option<f64>,
    pub max: Option<f64>,
    pub description: String,
    /// `ModelStructure/Outputs` `dependencies` of an output: the value references of the inputs it
    /// depends on at a communication point (the knowns of Co-Simulation without `Derivatives`);
    /// `None` writes no attribute, which the standard reads as "every input". A [`TableBuilder`]
    /// sets it from slots ([`TableBuilder::declare_dependencies`]).
    pub dependencies: Option<Vec<u32>>,
    /// `ModelStructure/InitialUnknowns` `dependencies` of an initial unknown: the value references
    /// of the knowns of Initialization Mode it depends on there (inputs and `initial="exact"`
    /// variables, FMI 2.0 section 2.2.8); `None`: every known.
    pub initial_dependencies: Option<Vec<u32>>,
    /// Model Exchange: the value reference of the continuous state this Real is the time
    /// derivative of (the `derivative` attribute; the variable is listed in
    /// `ModelStructure/Derivatives`, and the continuous state vector is the states of the
    /// derivatives in table order). A [`TableBuilder`] sets it from slots
    /// ([`TableBuilder::declare_derivatives`]).
    pub derivative: Option<u32>,
}

impl Variable {
    fn new(name: impl Into<String>, ty: VarType, description: impl Into<String>) -> Self {
        Variable {
            name: name.into(),
            vr: 0,
            ty,
            causality: Causality::Local,
            variability: Variability::Continuous,
            initial: None,
            start: None,
            unit: None,
            min: None,
            max: None,
            description: description.into(),
            dependencies: None,
            initial_dependencies: None,
            derivative: None,
        }
    }

    /// A Real parameter (`causality="parameter" variability="fixed" initial="exact"`).
    pub fn real_parameter(
        name: impl Into<String>,
        start: f64,
        unit: Option<&'static str>,
        description: impl Into<String>,
    ) -> Self {
        Variable {
            causality: Causality::Parameter,
            variability: Variability::Fixed,
            initial: Some(Initial::Exact),
            start: Some(Start::Real(start)),
            unit,
            ..Self::new(name, VarType::Real, description)
        }
    }

    /// An Integer parameter (fixed, exact).
    pub fn integer_parameter(name: impl Into<String>, start: i32, description: impl Into<String>) -> Self {
        Variable {
            causality: Causality::Parameter,
            variability: Variability::Fixed,
            initial: Some(Initial::Exact),
            start: Some(Start::Integer(start)),
            ..Self::new(name, VarType::Integer, description)
        }
    }

    /// A Boolean parameter (fixed, exact).
    pub fn boolean_parameter(name: impl Into<String>, start: bool, description: impl Into<String>) -> Self {
        Variable {
            causality: Causality::Parameter,
            variability: Variability::Fixed,
            initial: Some(Initial::Exact),
            start: Some(Start::Boolean(start)),
            ..Self::new(name, VarType::Boolean, description)
        }
    }

    /// A String parameter (fixed, exact).
    pub fn string_parameter(name: impl Into<String>, start: &str, description: impl Into<String>) -> Self {
        Variable {
            causality: Causality::Parameter,
            variability: Variability::Fixed,
            initial: Some(Initial::Exact),
            start: Some(Start::String(start.to_string())),
            ..Self::new(name, VarType::String, description)
        }
    }

    /// A continuous Real input (inputs carry a start value and no `initial`).
    pub fn real_input(
        name: impl Into<String>,
        start: f64,
        unit: Option<&'static str>,
        description: impl Into<String>,
    ) -> Self {
        Variable {
            causality: Causality::Input,
            variability: Variability::Continuous,
            start: Some(Start::Real(start)),
            unit,
            ..Self::new(name, VarType::Real, description)
        }
    }

    /// A discrete Integer input.
    pub fn integer_input(name: impl Into<String>, start: i32, description: impl Into<String>) -> Self {
        Variable {
            causality: Causality::Input,
            variability: Variability::Discrete,
            start: Some(Start::Integer(start)),
            ..Self::new(name, VarType::Integer, description)
        }
    }

    /// A continuous Real output, `initial="calculated"` (no start value).
    pub fn real_output(name: impl Into<String>, unit: Option<&'static str>, description: impl Into<String>) -> Self {
        Variable {
            causality: Causality::Output,
            variability: Variability::Continuous,
            initial: Some(Initial::Calculated),
            unit,
            ..Self::new(name, VarType::Real, description)
        }
    }

    /// A continuous Real local variable, `initial="calculated"` (e.g. a state derivative that is
    /// not an output).
    pub fn real_local(name: impl Into<String>, unit: Option<&'static str>, description: impl Into<String>) -> Self {
        Variable { causality: Causality::Local, ..Self::real_output(name, unit, description) }
    }

    /// A discrete Real output (piecewise constant, e.g. an event time).
    pub fn real_discrete_output(
        name: impl Into<String>,
        unit: Option<&'static str>,
        description: impl Into<String>,
    ) -> Self {
        Variable { variability: Variability::Discrete, ..Self::real_output(name, unit, description) }
    }

    /// A discrete Integer output, `initial="calculated"`.
    pub fn integer_output(name: impl Into<String>, description: impl Into<String>) -> Self {
        Variable {
            causality: Causality::Output,
            variability: Variability::Discrete,
            initial: Some(Initial::Calculated),
            ..Self::new(name, VarType::Integer, description)
        }
    }

    /// A discrete Boolean output, `initial="calculated"`.
    pub fn boolean_output(name: impl Into<String>, description: impl Into<String>) -> Self {
        Variable {
            causality: Causality::Output,
            variability: Variability::Discrete,
            initial: Some(Initial::Calculated),
            ..Self::new(name, VarType::Boolean, description)
        }
    }

    /// Builder: set the value reference (for tables not numbered by a [`TableBuilder`]).
    pub fn with_vr(mut self, vr: u32) -> Self {
        self.vr = vr;
        self
    }

    /// Builder: set `min`.
    pub fn with_min(mut self, min: f64) -> Self {
        self.min = Some(min);
        self
    }

    /// Builder: set `max`.
    pub fn with_max(mut self, max: f64) -> Self {
        self.max = Some(max);
        self
    }

    /// Builder: make a parameter tunable (settable between steps).
    pub fn tunable(mut self) -> Self {
        self.variability = Variability::Tunable;
        self
    }

    /// Is it an initial unknown (`ModelStructure/InitialUnknowns`, FMI 2.0 section 2.2.8: an
    /// output with `initial` approx or calculated, or a calculated parameter)?
    /// A state derivative ([`Variable::derivative`]) with `initial` approx or calculated is one too
    /// (a state of that kind is as well: [`VariableTable::is_initial_unknown`] knows the states).
    pub fn is_initial_unknown(&self) -> bool {
        let computed = matches!(self.initial, Some(Initial::Approx) | Some(Initial::Calculated));
        (computed && (self.causality == Causality::Output || self.derivative.is_some()))
            || self.causality == Causality::CalculatedParameter
    }

    /// Is it a known of Initialization Mode (an input, an `initial="exact"` variable or the
    /// independent variable)?
    pub fn is_initial_known(&self) -> bool {
        matches!(self.causality, Causality::Input | Causality::Independent) || self.initial == Some(Initial::Exact)
    }

    /// May this variable be written in initialisation mode or before it?
    #[inline]
    pub fn settable_before_step_mode(&self) -> bool {
        matches!(self.causality, Causality::Input | Causality::Parameter)
            || (self.initial == Some(Initial::Exact) || self.initial == Some(Initial::Approx))
                && self.variability != Variability::Constant
    }

    /// May this variable be written between communication steps?
    #[inline]
    pub fn settable_in_step_mode(&self) -> bool {
        self.causality == Causality::Input
            || (self.causality == Causality::Parameter && self.variability == Variability::Tunable)
    }
}

/// A model's variables in value-reference order, each with what it stands for in the model
/// (its slot): [`TableBuilder::push`] gives a variable the value reference of its position.
#[derive(Debug, Clone)]
pub struct TableBuilder<S> {
    entries: Vec<(S, Variable)>,
}

impl<S> Default for TableBuilder<S> {
    fn default() -> Self {
        TableBuilder { entries: Vec::new() }
    }
}

impl<S: PartialEq + std::fmt::Debug> TableBuilder<S> {
    /// An empty table.
    pub fn new() -> Self {
        Self::default()
    }

    /// Appends `variable` for `slot`, with the next value reference (the number of variables
    /// pushed before it).
    pub fn push(&mut self, slot: S, variable: Variable) -> &mut Self {
        let vr = u32::try_from(self.entries.len()).expect("fewer than 2^32 variables");
        self.entries.push((slot, variable.with_vr(vr)));
        self
    }

    /// Declares the dependencies of the unknowns pushed so far, by slot: `of(slot)` gives `(step,
    /// initial)`, the knowns the unknown depends on at a communication point (inputs) and in
    /// Initialization Mode (inputs and `initial="exact"` variables), or `None` (the attribute is
    /// left out: every known). Call it once every row is pushed.
    ///
    /// # Panics
    /// If a dependency names a slot that is not in the table (a programming error of the model).
    pub fn declare_dependencies(&mut self, of: impl Fn(&S) -> Option<(Vec<S>, Vec<S>)>) -> &mut Self {
        let vrs = |entries: &[(S, Variable)], slots: Vec<S>| -> Vec<u32> {
            let vr = |s: &S| entries.iter().find(|(e, _)| e == s).map(|(_, v)| v.vr);
            slots.iter().map(|s| vr(s).unwrap_or_else(|| panic!("dependency on {s:?}, not in the table"))).collect()
        };
        for i in 0..self.entries.len() {
            if let Some((step, initial)) = of(&self.entries[i].0) {
                let (step, initial) = (vrs(&self.entries, step), vrs(&self.entries, initial));
                let v = &mut self.entries[i].1;
                (v.dependencies, v.initial_dependencies) = (Some(step), Some(initial));
            }
        }
        self
    }

    /// Declares the state derivatives of Model Exchange by slot: `of(slot)` gives the slot of the
    /// continuous state the variable is the derivative of (`None`: not a derivative). The
    /// continuous state vector is the states of the derivatives in table order.
    ///
    /// # Panics
    /// If a state names a slot that is not in the table (a programming error of the model).
    pub fn declare_derivatives(&mut self, of: impl Fn(&S) -> Option<S>) -> &mut Self {
        for i in 0..self.entries.len() {
            if let Some(state) = of(&self.entries[i].0) {
                let vr = self.entries.iter().find(|(e, _)| *e == state).map(|(_, v)| v.vr);
                let vr = vr.unwrap_or_else(|| panic!("derivative of {state:?}, not in the table"));
                self.entries[i].1.derivative = Some(vr);
            }
        }
        self
    }

    /// The slots and variables, in value-reference order (`entries[vr]`).
    pub fn into_entries(self) -> Vec<(S, Variable)> {
        self.entries
    }
}

/// A unit of `UnitDefinitions`: name and SI base-unit exponents.
#[derive(Debug, Clone, PartialEq)]
pub struct UnitDef {
    pub name: &'static str,
    pub kg: i32,
    pub m: i32,
    pub s: i32,
    pub rad: i32,
}

impl UnitDef {
    pub const fn new(name: &'static str, kg: i32, m: i32, s: i32, rad: i32) -> Self {
        UnitDef { name, kg, m, s, rad }
    }
}

/// The units this project's FMUs use, in SI.
pub fn si_units() -> Vec<UnitDef> {
    vec![
        UnitDef::new("s", 0, 0, 1, 0),
        UnitDef::new("m", 0, 1, 0, 0),
        UnitDef::new("kg", 1, 0, 0, 0),
        UnitDef::new("kg.m2", 1, 2, 0, 0),
        UnitDef::new("rad", 0, 0, 0, 1),
        UnitDef::new("rad/s", 0, 0, -1, 1),
        UnitDef::new("rad/s2", 0, 0, -2, 1),
        UnitDef::new("m/s", 0, 1, -1, 0),
        UnitDef::new("m/s2", 0, 1, -2, 0),
        UnitDef::new("N", 1, 1, -2, 0),
        UnitDef::new("N.m", 1, 2, -2, 0),
        UnitDef::new("N.m/rad", 1, 2, -2, -1),
        UnitDef::new("J", 1, 2, -2, 0),
        UnitDef::new("1", 0, 0, 0, 0),
    ]
}

/// `DefaultExperiment` of modelDescription.xml.
#[derive(Debug, Clone, PartialEq)]
pub struct DefaultExperiment {
    pub start_time: f64,
    pub stop_time: f64,
    pub tolerance: f64,
    pub step_size: f64,
}

/// Everything about an FMU that is not a variable.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelInfo {
    pub model_name: &'static str,
    /// Also the name of the shared library and of the `.fmu` file.
    pub model_identifier: &'static str,
    /// `{xxxxxxxx-xxxx-xxxx-xxxx-xxxxxxxxxxxx}`; checked by `fmi2Instantiate`.
    pub guid: &'static str,
    pub description: &'static str,
    pub version: &'static str,
    pub author: &'static str,
    pub units: Vec<UnitDef>,
    pub default_experiment: DefaultExperiment,
    /// Whether the FMU needs files from `resources/` (read via `fmuResourceLocation`).
    pub needs_resources: bool,
}

/// What the getters and setters check of a value reference, in one byte: the variable's type
/// and when it may be written. Derived from the [`Variable`] once, in [`VariableTable::new`], so
/// that a whole get or set call is validated with one load and one mask per value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Access(u8);

impl Access {
    /// No variable has the value reference.
    pub const NONE: Access = Access(0);
    const BEFORE_STEP_MODE: u8 = 1 << 4;
    const IN_STEP_MODE: u8 = 1 << 5;

    const fn type_bit(ty: VarType) -> u8 {
        1 << ty as u8
    }

    /// The access of a variable.
    pub fn of(v: &Variable) -> Access {
        let before = if v.settable_before_step_mode() { Self::BEFORE_STEP_MODE } else { 0 };
        let step = if v.settable_in_step_mode() { Self::IN_STEP_MODE } else { 0 };
        Access(Self::type_bit(v.ty) | before | step)
    }

    /// What reading a variable of type `ty` needs.
    pub const fn read(ty: VarType) -> Access {
        Access(Self::type_bit(ty))
    }

    /// What writing a variable of type `ty` needs, between communication steps (`step_mode`)
    /// or before them (instantiated or in initialisation mode).
    pub const fn write(ty: VarType, step_mode: bool) -> Access {
        Access(Self::type_bit(ty) | if step_mode { Self::IN_STEP_MODE } else { Self::BEFORE_STEP_MODE })
    }

    /// Does the variable meet `need` (of [`Access::read`] or [`Access::write`])?
    #[inline]
    pub fn allows(self, need: Access) -> bool {
        self.0 & need.0 == need.0
    }
}

/// One dependency list to check: its name, the list, whether the variable may have it, what a
/// known of it is, and that in words.
type DependencyList<'a> = (&'a str, &'a Option<Vec<u32>>, bool, &'a dyn Fn(&Variable) -> bool, &'a str);

/// A model's variable table with lookups.
#[derive(Debug, Clone)]
pub struct VariableTable {
    vars: Vec<Variable>,
    /// `(vr, index into vars)`, sorted by `vr`.
    by_vr: Vec<(u32, usize)>,
    /// `vr -> (index into vars, access)` (`(u32::MAX, Access::NONE)` where no variable has that
    /// value reference) when the value references are dense (at most four slots per variable,
    /// as in this project's FMUs, where the value reference is the index); empty otherwise, and
    /// `by_vr` is searched. [`Self::access`] is on every get/set's path.
    dense: Vec<(u32, Access)>,
}

impl VariableTable {
    /// Builds the table, checking what the standard requires of it.
    ///
    /// # Panics
    /// On a malformed table (duplicate name or value reference, a start value
    /// of the wrong type, ...): a programming error of the model, caught by its
    /// unit tests, never at run time across the C ABI.
    pub fn new(vars: Vec<Variable>) -> Self {
        if let Err(e) = Self::check(&vars) {
            panic!("malformed variable table: {e}");
        }
        let mut by_vr: Vec<(u32, usize)> = vars.iter().enumerate().map(|(i, v)| (v.vr, i)).collect();
        by_vr.sort_unstable();
        let slots = by_vr.last().map_or(0, |&(vr, _)| vr as usize + 1);
        let mut dense = Vec::new();
        if slots <= 4 * vars.len() {
            dense = vec![(u32::MAX, Access::NONE); slots];
            for &(vr, i) in &by_vr {
                dense[vr as usize] = (i as u32, Access::of(&vars[i]));
            }
        }
        VariableTable { vars, by_vr, dense }
    }

    fn check(vars: &[Variable]) -> Result<(), String> {
        let mut names = std::collections::HashSet::new();
        let mut vrs = std::collections::HashSet::new();
        for v in vars {
            if !names.insert(v.name.as_str()) {
                return Err(format!("duplicate name {}", v.name));
            }
            if !vrs.insert(v.vr) {
                return Err(format!("duplicate value reference {} ({})", v.vr, v.name));
            }
            let ok = matches!(
                (&v.start, v.ty),
                (None, _)
                    | (Some(Start::Real(_)), VarType::Real)
                    | (Some(Start::Integer(_)), VarType::Integer)
                    | (Some(Start::Boolean(_)), VarType::Boolean)
                    | (Some(Start::String(_)), VarType::String)
            );
            if !ok {
                return Err(format!("start value of {} does not match its type", v.name));
            }
            if v.initial == Some(Initial::Calculated) && v.start.is_some() {
                return Err(format!("{} is initial=calculated and must not have a start value", v.name));
            }
            if v.unit.is_some() && v.ty != VarType::Real {
                return Err(format!("{} has a unit but is not Real", v.name));
            }
            if v.description.trim().is_empty() {
                return Err(format!("{} has no description", v.name));
            }
        }
        Self::check_dependencies(vars)
    }

    /// Dependencies only of outputs, state derivatives and initial unknowns, each on a known of its
    /// kind (an input or a continuous state; a known of Initialization Mode), once; derivatives of
    /// distinct Real variables.
    fn check_dependencies(vars: &[Variable]) -> Result<(), String> {
        let by_vr: std::collections::HashMap<u32, &Variable> = vars.iter().map(|v| (v.vr, v)).collect();
        let mut states = std::collections::HashSet::new();
        for v in vars {
            let Some(x) = v.derivative else { continue };
            match by_vr.get(&x) {
                Some(s) if s.ty == VarType::Real && v.ty == VarType::Real && x != v.vr => {}
                _ => return Err(format!("{}: derivative of value reference {x}, which is not another Real", v.name)),
            }
            if !states.insert(x) {
                return Err(format!("{}: a second derivative of value reference {x}", v.name));
            }
        }
        let states = &states;
        for v in vars {
            let is_known = |k: &Variable| k.causality == Causality::Input || states.contains(&k.vr);
            let is_unknown = v.causality == Causality::Output || v.derivative.is_some();
            let initial_known = |k: &Variable| k.is_initial_known();
            let lists: [DependencyList<'_>; 2] = [
                ("dependencies", &v.dependencies, is_unknown, &is_known, "an input or a continuous state"),
                (
                    "initial dependencies",
                    &v.initial_dependencies,
                    v.is_initial_unknown() || (states.contains(&v.vr) && v.initial != Some(Initial::Exact)),
                    &initial_known,
                    "a known of Initialization Mode",
                ),
            ];
            for (what, list, allowed, is_known, known) in lists {
                let Some(list) = list else { continue };
                if !allowed {
                    return Err(format!("{} has {what} but is not an unknown of that kind", v.name));
                }
                let mut seen = std::collections::HashSet::new();
                for vr in list {
                    let Some(k) = by_vr.get(vr) else {
                        return Err(format!("{}: {what} name value reference {vr}, which no variable has", v.name));
                    };
                    if !is_known(k) {
                        return Err(format!("{}: {what} name {}, which is not {known}", v.name, k.name));
                    }
                    if !seen.insert(*vr) {
                        return Err(format!("{}: {what} name {} twice", v.name, k.name));
                    }
                }
            }
        }
        Ok(())
    }

    pub fn iter(&self) -> impl Iterator<Item = &Variable> {
        self.vars.iter()
    }

    pub fn as_slice(&self) -> &[Variable] {
        &self.vars
    }

    #[inline]
    pub fn by_vr(&self, vr: u32) -> Option<&Variable> {
        if !self.dense.is_empty() {
            return self.vars.get(self.dense.get(vr as usize)?.0 as usize);
        }
        let i = self.by_vr.binary_search_by_key(&vr, |&(r, _)| r).ok()?;
        Some(&self.vars[self.by_vr[i].1])
    }

    /// The type and settability of the variable `vr` ([`Access::NONE`] if there is none).
    #[inline]
    pub fn access(&self, vr: u32) -> Access {
        if !self.dense.is_empty() {
            return self.dense.get(vr as usize).map_or(Access::NONE, |e| e.1);
        }
        self.by_vr(vr).map_or(Access::NONE, Access::of)
    }

    pub fn by_name(&self, name: &str) -> Option<&Variable> {
        self.vars.iter().find(|v| v.name == name)
    }

    /// Value reference of a variable by name.
    ///
    /// # Panics
    /// If the name is not in the table (a programming error).
    pub fn vr(&self, name: &str) -> u32 {
        self.by_name(name).unwrap_or_else(|| panic!("no variable named {name}")).vr
    }

    /// Model Exchange: `(derivative, state)` value references of the continuous states, in table
    /// order of the derivatives (the order of `ModelStructure/Derivatives` and of the state vector).
    pub fn derivatives(&self) -> Vec<(u32, u32)> {
        self.vars.iter().filter_map(|v| v.derivative.map(|x| (v.vr, x))).collect()
    }

    /// Whether `v` is an initial unknown of the table: [`Variable::is_initial_unknown`], or a
    /// continuous state with `initial` approx or calculated.
    pub fn is_initial_unknown(&self, v: &Variable) -> bool {
        v.is_initial_unknown()
            || (matches!(v.initial, Some(Initial::Approx) | Some(Initial::Calculated))
                && self.vars.iter().any(|d| d.derivative == Some(v.vr)))
    }

    /// The outputs, in table order (for `ModelStructure/Outputs`).
    pub fn outputs(&self) -> impl Iterator<Item = &Variable> {
        self.vars.iter().filter(|v| v.causality == Causality::Output)
    }
}

#[cfg(test)]
mod tests;
