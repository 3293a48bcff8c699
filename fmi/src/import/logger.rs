//! The logger callback handed to FMUs (on variadics see the [`import`](super) module) and its messages.

use super::library::cstr_lossy;
use super::Status;
use crate::abi::*;
use std::sync::Mutex;

/// One message of the FMU's logger.
#[derive(Debug, Clone, PartialEq)]
pub struct LogMessage {
    /// Instance name the FMU reported.
    pub instance: String,
    /// Status of the message.
    pub status: Status,
    /// Log category.
    pub category: String,
    /// The text.
    pub message: String,
}

pub(super) type LogSink = Box<dyn FnMut(&LogMessage) + Send>;

pub(super) struct LogTarget {
    pub(super) messages: Mutex<Vec<LogMessage>>,
    pub(super) sink: Mutex<Option<LogSink>>,
}

/// The logger handed to FMUs (see the `import` module documentation on variadics).
unsafe extern "C" fn logger_callback(
    env: fmi2ComponentEnvironment,
    instance: fmi2String,
    status: fmi2Status,
    category: fmi2String,
    format: fmi2String,
    arg: *const libc::c_char,
) {
    let _ = std::panic::catch_unwind(|| {
        if env.is_null() {
            return;
        }
        // SAFETY: env is the LogTarget boxed by the Instance, alive while it is.
        let target = unsafe { &*(env as *const LogTarget) };
        let fmt = cstr_lossy(format);
        let message = if fmt == "%s" { cstr_lossy(arg) } else { fmt };
        let m = LogMessage {
            instance: cstr_lossy(instance),
            status: status.into(),
            category: cstr_lossy(category),
            message,
        };
        if let Some(s) = target.sink.lock().unwrap_or_else(|p| p.into_inner()).as_mut() {
            s(&m);
        }
        target.messages.lock().unwrap_or_else(|p| p.into_inner()).push(m);
    });
}

pub(super) fn variadic_logger() -> fmi2CallbackLogger {
    type Fixed = unsafe extern "C" fn(
        fmi2ComponentEnvironment,
        fmi2String,
        fmi2Status,
        fmi2String,
        fmi2String,
        *const libc::c_char,
    );
    type Variadic = unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
    #[cfg(not(all(target_os = "linux", any(target_arch = "x86_64", target_arch = "aarch64"))))]
    compile_error!("the import logger relies on the linux64 variadic calling convention");
    // SAFETY: see the `import` module documentation: on the targeted calling
    // conventions a variadic call passes its first extra pointer argument
    // where this non-variadic function reads its sixth parameter.
    Some(unsafe { std::mem::transmute::<Fixed, Variadic>(logger_callback as Fixed) })
}
