//! Logging of one instance: the FMI log categories, their on/off switches
//! and the sink the messages go to (the master's C logger, a Rust closure
//! in tests, or nowhere).
//!
//! # Policy
//! * Messages about a call's own status (`fmi2Warning`, `fmi2Discard`,
//!   `fmi2Error`, `fmi2Fatal`) are **always** passed to the logger when the
//!   master gave one, whatever `loggingOn` and `fmi2SetDebugLogging` say:
//!   the standard expects the logger to have been called when such a status
//!   is returned.
//! * Everything else (model events, the call trace of `logAll`) is passed
//!   only when its category is enabled.
//! * `loggingOn` of `fmi2Instantiate` enables or disables every category;
//!   `fmi2SetDebugLogging` then switches all of them (`nCategories == 0`)
//!   or the named ones. `logAll` passes every category's messages.
//! * Exception: `logCalls`, a trace line for each `fmi2*` call, is only
//!   switched when named explicitly in `fmi2SetDebugLogging` (neither by
//!   `loggingOn` nor by `nCategories == 0` nor by `logAll`): it would
//!   flood a master that merely asked for debug messages.

#![warn(missing_docs)]

use crate::abi::*;
use std::ffi::CString;

/// The log categories every FMU of this layer declares, with descriptions.
pub const STANDARD_CATEGORIES: &[(&str, &str)] = &[
    ("logEvents", "Model events: contact changes, discrete state changes, termination"),
    ("logStatusWarning", "Messages of calls that return fmi2Warning"),
    ("logStatusDiscard", "Messages of calls that return fmi2Discard"),
    ("logStatusError", "Messages of calls that return fmi2Error"),
    ("logStatusFatal", "Messages of calls that return fmi2Fatal"),
    ("logAll", "Every message of every category (except logCalls)"),
    ("logCalls", "A trace line for each fmi2 function call (only when named in fmi2SetDebugLogging)"),
];

/// The category that switches every other one (but [`LOG_CALLS`]).
pub const LOG_ALL: &str = "logAll";
/// The category of the call trace.
pub const LOG_CALLS: &str = "logCalls";

/// The category of a status message.
pub fn status_category(status: fmi2Status) -> &'static str {
    match status {
        fmi2Warning => "logStatusWarning",
        fmi2Discard => "logStatusDiscard",
        fmi2Error => "logStatusError",
        fmi2Fatal => "logStatusFatal",
        _ => "logEvents",
    }
}

/// The status a model message of this category is reported with.
pub fn category_status(category: &str) -> fmi2Status {
    match category {
        "logStatusWarning" => fmi2Warning,
        "logStatusDiscard" => fmi2Discard,
        "logStatusError" => fmi2Error,
        "logStatusFatal" => fmi2Fatal,
        _ => fmi2OK,
    }
}

/// A Rust message sink: `(status, category, message)`.
pub type RustSink = Box<dyn FnMut(fmi2Status, &str, &str) + Send>;

/// Where messages go.
pub enum Sink {
    /// No logger: messages are dropped.
    Silent,
    /// The master's C callback and its environment pointer.
    C {
        /// The callback (non-NULL).
        logger: unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...),
        /// `componentEnvironment` of the callbacks struct.
        env: fmi2ComponentEnvironment,
    },
    /// A Rust closure (unit tests, Rust masters linking a model directly).
    Rust(RustSink),
}

impl Sink {
    /// The sink of a callbacks struct: its logger, or silence if it is NULL.
    pub fn from_callbacks(cb: &fmi2CallbackFunctions) -> Sink {
        match cb.logger {
            Some(logger) => Sink::C { logger, env: cb.componentEnvironment },
            None => Sink::Silent,
        }
    }
}

/// One log category and its switch.
#[derive(Debug, Clone)]
pub struct Category {
    /// Name as declared in `LogCategories`.
    pub name: &'static str,
    /// Description as declared in `LogCategories`.
    pub description: &'static str,
    /// Whether non-status messages of this category are passed on.
    pub enabled: bool,
}

/// The logger of one instance.
pub struct Logger {
    sink: Sink,
    instance_name: CString,
    categories: Vec<Category>,
    /// Whether [`LOG_CALLS`] is enabled: [`Logger::trace`] runs on every call.
    calls: bool,
}

/// Turns arbitrary text into a C string, replacing interior NULs.
pub(crate) fn c_string(s: &str) -> CString {
    CString::new(s.replace('\0', "\u{FFFD}")).unwrap_or_default()
}

impl Logger {
    /// A logger for `instance_name` with the standard categories followed by
    /// `model_categories`, all enabled or disabled according to `logging_on`.
    pub fn new(
        sink: Sink,
        instance_name: &str,
        model_categories: &[(&'static str, &'static str)],
        logging_on: bool,
    ) -> Self {
        let categories = all_categories(model_categories)
            .into_iter()
            .map(|(name, description)| Category { name, description, enabled: logging_on && name != LOG_CALLS })
            .collect();
        Logger { sink, instance_name: c_string(instance_name), categories, calls: false }
    }

    /// The instance name messages are reported under.
    pub fn instance_name(&self) -> &str {
        self.instance_name.to_str().unwrap_or("?")
    }

    /// The categories and their switches.
    pub fn categories(&self) -> &[Category] {
        &self.categories
    }

    /// Is `category` passed on (it, or `logAll`, is enabled)? Unknown
    /// categories follow `logAll`; `logCalls` only follows itself.
    pub fn enabled(&self, category: &str) -> bool {
        let mut all = false;
        let mut this = false;
        for c in &self.categories {
            if c.name == LOG_ALL {
                all = c.enabled;
            }
            if c.name == category {
                this = c.enabled;
            }
        }
        this || (all && category != LOG_CALLS)
    }

    /// `fmi2SetDebugLogging`: switch every category (`names` empty) or the
    /// named ones. Unknown names are refused before anything changes.
    pub fn set_debug_logging(&mut self, on: bool, names: &[&str]) -> Result<(), String> {
        if names.is_empty() {
            self.categories.iter_mut().filter(|c| c.name != LOG_CALLS).for_each(|c| c.enabled = on);
            return Ok(());
        }
        if let Some(bad) = names.iter().find(|n| !self.categories.iter().any(|c| c.name == **n)) {
            let known: Vec<&str> = self.categories.iter().map(|c| c.name).collect();
            return Err(format!("unknown log category \"{bad}\" (known: {})", known.join(", ")));
        }
        for c in self.categories.iter_mut().filter(|c| names.contains(&c.name)) {
            c.enabled = on;
        }
        self.calls = self.enabled(LOG_CALLS);
        Ok(())
    }

    /// Passes a message on unconditionally.
    pub fn emit(&mut self, status: fmi2Status, category: &str, message: &str) {
        match &mut self.sink {
            Sink::Silent => {}
            Sink::Rust(f) => f(status, category, message),
            Sink::C { logger, env } => {
                let cat = c_string(category);
                let msg = c_string(message);
                // SAFETY: the master promised a valid logger; the format is a
                // literal "%s" with exactly one C-string argument.
                unsafe {
                    logger(*env, self.instance_name.as_ptr(), status, cat.as_ptr(), c"%s".as_ptr(), msg.as_ptr())
                };
            }
        }
    }

    /// Passes a message on if its category is enabled.
    pub fn log(&mut self, status: fmi2Status, category: &str, message: &str) {
        if self.enabled(category) {
            self.emit(status, category, message);
        }
    }

    /// Reports the message of a call returning `status` (always passed on
    /// unless `status` is fmi2OK, in which case it follows the category).
    pub fn status(&mut self, status: fmi2Status, message: &str) {
        let category = status_category(status);
        if status == fmi2OK {
            self.log(status, category, message);
        } else {
            self.emit(status, category, message);
        }
    }

    /// Trace line of a call (only under `logCalls`).
    #[inline]
    pub fn trace(&mut self, message: &str) {
        if self.calls {
            self.emit(fmi2OK, LOG_CALLS, message);
        }
    }
}

/// The standard categories followed by the model's (duplicates dropped).
pub fn all_categories(model_categories: &[(&'static str, &'static str)]) -> Vec<(&'static str, &'static str)> {
    let mut v: Vec<(&'static str, &'static str)> = STANDARD_CATEGORIES.to_vec();
    for c in model_categories {
        if !v.iter().any(|(n, _)| *n == c.0) {
            v.push(*c);
        }
    }
    v
}

/// The adapter a model logs through ([`crate::model::Log`]).
pub struct ModelLog<'a> {
    /// The instance's logger.
    pub logger: &'a mut Logger,
}

impl crate::model::Log for ModelLog<'_> {
    fn log(&mut self, category: &str, message: &str) {
        self.logger.log(category_status(category), category, message);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::{Arc, Mutex};

    /// The messages a capturing logger received: (status, category, message).
    type Captured = Arc<Mutex<Vec<(fmi2Status, String, String)>>>;

    fn capture() -> (Logger, Captured) {
        let got = Arc::new(Mutex::new(Vec::new()));
        let g = got.clone();
        let sink = Sink::Rust(Box::new(move |s, c, m| g.lock().unwrap().push((s, c.to_string(), m.to_string()))));
        (Logger::new(sink, "inst", &[("logPhysics", "physics")], false), got)
    }

    #[test]
    fn status_messages_always_pass_others_follow_switches() {
        let (mut l, got) = capture();
        l.log(fmi2OK, "logEvents", "hidden");
        l.status(fmi2Error, "shown");
        l.trace("hidden trace");
        assert_eq!(got.lock().unwrap().len(), 1);
        l.set_debug_logging(true, &["logEvents"]).unwrap();
        l.log(fmi2OK, "logEvents", "shown 2");
        l.log(fmi2OK, "logPhysics", "hidden 2");
        assert_eq!(got.lock().unwrap().len(), 2);
        l.set_debug_logging(true, &[]).unwrap();
        l.log(fmi2OK, "logPhysics", "shown 3");
        l.trace("trace hidden: logCalls must be named");
        assert_eq!(got.lock().unwrap().len(), 3);
        l.set_debug_logging(true, &["logCalls"]).unwrap();
        l.trace("trace");
        assert_eq!(got.lock().unwrap().len(), 4);
        assert!(l.set_debug_logging(false, &["logEvents", "nope"]).is_err());
        assert!(l.enabled("logEvents"), "a refused call must change nothing");
    }
}
