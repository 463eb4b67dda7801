//! The panic boundary: a panic inside a run is a bug in agvlab (user input never
//! panics, it is rejected or classified), but when one happens the user gets the run's
//! files as far as they go, an outcome `internal_error` with the message, and one line
//! on the terminal — not a backtrace.
//!
//! [`catch`] runs a closure and turns a panic into [`Caught`]. The binary installs
//! [`install_hook`] first, which keeps the panic's location and backtrace for the
//! catcher (written to `internal_error.txt` in the run directory) instead of printing
//! them; a library user without the hook sees Rust's default panic message and gets
//! the message alone.
//!
//! For testing the boundary, the environment variable `AGVLAB_INJECT_PANIC_AT_S` makes
//! the loops panic on purpose at that simulated time ([`injected_panic_time`]).

use std::cell::RefCell;

pub use crate::sim::report::outcome::Caught;

thread_local! {
    static LAST_PANIC: RefCell<Option<(String, String)>> = const { RefCell::new(None) };
}

/// Installs the process-wide panic hook that records each panic's location and
/// backtrace for [`catch`] instead of printing them (the `agvlab` binary calls this).
pub fn install_hook() {
    std::panic::set_hook(Box::new(|info| {
        let location = info.location().map_or_else(String::new, |l| {
            format!(" at {}:{}:{}", l.file(), l.line(), l.column())
        });
        let message = format!("{}{location}", payload_text(info.payload()));
        let backtrace = std::backtrace::Backtrace::force_capture().to_string();
        LAST_PANIC.with(|p| *p.borrow_mut() = Some((message, backtrace)));
    }));
}

fn payload_text(payload: &dyn std::any::Any) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| (*s).to_owned())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "panic with a non-text payload".to_owned())
}

/// Runs `f`; a panic inside it becomes [`Caught`].
///
/// # Errors
/// [`Caught`] when `f` panicked.
pub fn catch<T>(f: impl FnOnce() -> T) -> Result<T, Caught> {
    LAST_PANIC.with(|p| p.borrow_mut().take());
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).map_err(|payload| {
        match LAST_PANIC.with(|p| p.borrow_mut().take()) {
            Some((message, backtrace)) => Caught {
                message,
                backtrace: Some(backtrace),
            },
            None => Caught {
                message: payload_text(payload.as_ref()),
                backtrace: None,
            },
        }
    })
}

/// The simulated time at which the loops panic on purpose, from
/// `AGVLAB_INJECT_PANIC_AT_S` (tests of the panic boundary; unset in normal use).
#[must_use]
pub fn injected_panic_time() -> Option<f64> {
    std::env::var("AGVLAB_INJECT_PANIC_AT_S")
        .ok()
        .and_then(|v| v.trim().parse::<f64>().ok())
        .filter(|t| t.is_finite())
}

/// Panics if `t_s` has reached the injected time (see [`injected_panic_time`]).
///
/// # Panics
/// On purpose, when asked to.
pub fn maybe_inject(injected: Option<f64>, t_s: f64) {
    if let Some(at) = injected
        && t_s >= at
    {
        panic!("injected panic at t = {t_s} s (AGVLAB_INJECT_PANIC_AT_S = {at})");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panic_becomes_a_caught_message() {
        assert_eq!(catch(|| 3), Ok(3));
        let c = catch(|| maybe_inject(Some(1.0), 2.0)).expect_err("panics");
        assert!(c.message.contains("injected panic at t = 2 s"), "{c:?}");
        assert!(catch(|| maybe_inject(Some(1.0), 0.5)).is_ok());
        assert!(c.report().contains("internal error"));
    }
}
