//! agvlab's FMI 2.0 co-simulation functions: the shared library `agvlab fmu` packs as
//! `binaries/<platform>/agvlab.<so|dylib|dll>`.
//!
//! Each `fmi2*` function is a thin shell over [`agvlab::fmu::Instance`] (safe Rust, in
//! the core crate): it checks the component pointer (a tag written at instantiation),
//! turns C arrays into slices, runs the call inside `catch_unwind` (a panic becomes
//! `fmi2Fatal` with its message through the logger, and the instance refuses further
//! calls), and hands every message the instance left to the master's logger (`"%s"`
//! with the text, so a `%` in it is never a format). There is no global state: each
//! instance owns its plant, and several run side by side in one process.
//!
//! Memory: the component and each saved state are a small tagged record allocated
//! through the master's `allocateMemory`/`freeMemory` (with `Box` if it passes none);
//! what they point to — the plant's bodies, the definition — is Rust's own heap.
//!
//! # Safety
//!
//! Every function is `unsafe extern "C"`: the master must pass pointers as the FMI 2.0
//! standard says (a component from `fmi2Instantiate` not yet freed, arrays of `nvr`
//! elements, writable output pointers). Null pointers and foreign components are
//! detected and refused; other invalid pointers cannot be.

#![allow(clippy::missing_safety_doc)]

use std::ffi::{CStr, CString, c_char, c_int, c_uint, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;
use std::sync::Arc;

use agvlab::fmu::{Definition, Instance, Status};

/// `fmi2Status`.
type Fmi2Status = c_int;
const FMI2_OK: Fmi2Status = 0;
const FMI2_WARNING: Fmi2Status = 1;
const FMI2_DISCARD: Fmi2Status = 2;
const FMI2_ERROR: Fmi2Status = 3;
const FMI2_FATAL: Fmi2Status = 4;

/// `fmi2Type`: co-simulation.
const FMI2_COSIMULATION: c_int = 1;
/// `fmi2StatusKind`.
const FMI2_LAST_SUCCESSFUL_TIME: c_int = 2;
const FMI2_TERMINATED: c_int = 3;

/// `fmi2CallbackLogger` (C-variadic: the message is a printf format).
type Logger =
    unsafe extern "C" fn(*mut c_void, *const c_char, Fmi2Status, *const c_char, *const c_char, ...);
/// `fmi2CallbackAllocateMemory`.
type Allocate = unsafe extern "C" fn(usize, usize) -> *mut c_void;
/// `fmi2CallbackFreeMemory`.
type Free = unsafe extern "C" fn(*mut c_void);
/// `fmi2StepFinished`.
type StepFinished = unsafe extern "C" fn(*mut c_void, Fmi2Status);

/// `fmi2CallbackFunctions`.
#[repr(C)]
pub struct CallbackFunctions {
    logger: Option<Logger>,
    allocate_memory: Option<Allocate>,
    free_memory: Option<Free>,
    step_finished: Option<StepFinished>,
    component_environment: *mut c_void,
}

/// Tags of the records handed to the master.
const COMPONENT_TAG: u64 = 0x6167_766c_6162_2d63; // "agvlab-c"
const STATE_TAG: u64 = 0x6167_766c_6162_2d73; // "agvlab-s"

/// The record a master holds (`fmi2Component` or `fmi2FMUstate`), allocated through its
/// callbacks.
#[repr(C)]
struct Handle<T> {
    tag: u64,
    inner: *mut T,
    /// Whether the record came from the master's allocator (else from `Box`).
    from_master: bool,
}

/// One instance with what talks to the master.
struct Component {
    name: CString,
    logger: Option<Logger>,
    environment: *mut c_void,
    allocate: Option<Allocate>,
    free: Option<Free>,
    logging_on: bool,
    instance: Instance,
    /// Set once a call panicked: the instance refuses everything but freeing it.
    broken: Option<String>,
}

fn status_code(s: Status) -> Fmi2Status {
    match s {
        Status::Ok => FMI2_OK,
        Status::Warning => FMI2_WARNING,
        Status::Discard => FMI2_DISCARD,
        Status::Error => FMI2_ERROR,
        Status::Fatal => FMI2_FATAL,
    }
}

fn category(s: Status) -> &'static CStr {
    match s {
        Status::Ok => c"logInfo",
        Status::Warning => c"logStatusWarning",
        Status::Discard => c"logStatusDiscard",
        Status::Error => c"logStatusError",
        Status::Fatal => c"logStatusFatal",
    }
}

/// A C string of `s` (a NUL inside is replaced).
fn c_text(s: &str) -> CString {
    CString::new(s.replace('\0', "?")).unwrap_or_default()
}

/// Calls `logger` with `"%s"` and `message`.
unsafe fn log_with(
    logger: Option<Logger>,
    environment: *mut c_void,
    name: &CStr,
    status: Status,
    message: &str,
) {
    if let Some(log) = logger {
        let text = c_text(message);
        // SAFETY: the master's logger, called as fmi2CallbackLogger with a format
        // that consumes exactly the one string argument.
        unsafe {
            log(
                environment,
                name.as_ptr(),
                status_code(status),
                category(status).as_ptr(),
                c"%s".as_ptr(),
                text.as_ptr(),
            );
        }
    }
}

impl Component {
    /// Hands the instance's messages to the logger (information only with logging on).
    fn flush(&mut self) {
        for (status, message) in self.instance.take_messages() {
            if status == Status::Ok && !self.logging_on {
                continue;
            }
            // SAFETY: the logger and environment the master gave at instantiation.
            unsafe { log_with(self.logger, self.environment, &self.name, status, &message) };
        }
    }

    fn log(&mut self, status: Status, message: String) {
        if status == Status::Ok && !self.logging_on {
            return;
        }
        // SAFETY: as in `flush`.
        unsafe { log_with(self.logger, self.environment, &self.name, status, &message) };
    }
}

/// Allocates a tagged record for `inner` through the master's `allocate` (else `Box`).
fn new_handle<T>(
    tag: u64,
    inner: T,
    allocate: Option<Allocate>,
    free: Option<Free>,
) -> *mut Handle<T> {
    let inner = Box::into_raw(Box::new(inner));
    if let (Some(alloc), Some(free)) = (allocate, free) {
        // SAFETY: the master's allocator (calloc-like), asked for one record.
        let p = unsafe { alloc(1, std::mem::size_of::<Handle<T>>()) }.cast::<Handle<T>>();
        if !p.is_null() {
            if p.align_offset(std::mem::align_of::<Handle<T>>()) == 0 {
                // SAFETY: fresh memory of the record's size and alignment.
                unsafe {
                    p.write(Handle {
                        tag,
                        inner,
                        from_master: true,
                    });
                }
                return p;
            }
            // SAFETY: unused memory of the master's, back to its own free.
            unsafe { free(p.cast()) };
        }
    }
    Box::into_raw(Box::new(Handle {
        tag,
        inner,
        from_master: false,
    }))
}

/// Frees a record made by [`new_handle`] and its contents.
unsafe fn free_handle<T>(h: *mut Handle<T>, free: Option<Free>) {
    // SAFETY: `h` was checked by the caller to be a live record of ours.
    unsafe {
        let inner = (*h).inner;
        let from_master = (*h).from_master;
        (*h).tag = 0;
        drop(Box::from_raw(inner));
        if from_master {
            if let Some(f) = free {
                f(h.cast());
            }
        } else {
            drop(Box::from_raw(h));
        }
    }
}

/// The component behind `c`, if it is one of ours.
unsafe fn component<'a>(c: *mut c_void) -> Option<&'a mut Component> {
    let h = c.cast::<Handle<Component>>();
    if h.is_null() || h.align_offset(std::mem::align_of::<Handle<Component>>()) != 0 {
        return None;
    }
    // SAFETY: a non-null, aligned pointer the master says is a component; the tag
    // tells ours from anything else it could be.
    unsafe {
        if (*h).tag != COMPONENT_TAG || (*h).inner.is_null() {
            return None;
        }
        Some(&mut *(*h).inner)
    }
}

/// The panic's message.
fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| (*s).to_owned())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic without a message".to_owned())
}

/// Runs `f` on the component behind `c` behind the panic boundary, then flushes its
/// messages.
unsafe fn with(c: *mut c_void, what: &str, f: impl FnOnce(&mut Component) -> Status) -> Fmi2Status {
    // SAFETY: checked by `component`.
    let Some(comp) = (unsafe { component(c) }) else {
        return FMI2_ERROR;
    };
    if let Some(why) = comp.broken.clone() {
        comp.log(
            Status::Error,
            format!(
                "{what}: the instance failed earlier ({why}); only fmi2FreeInstance is allowed"
            ),
        );
        return FMI2_ERROR;
    }
    let status = match catch_unwind(AssertUnwindSafe(|| f(&mut *comp))) {
        Ok(s) => s,
        Err(p) => {
            let why = format!(
                "internal error in {what} (a bug in agvlab): {}",
                panic_text(&*p)
            );
            comp.broken = Some(why.clone());
            let _ = comp.instance.take_messages();
            comp.log(Status::Fatal, why);
            return FMI2_FATAL;
        }
    };
    comp.flush();
    status_code(status)
}

/// A slice of `n` elements at `p` (empty for `n = 0`); `None` for a null `p` with `n > 0`.
unsafe fn slice<'a, T>(p: *const T, n: usize) -> Option<&'a [T]> {
    if n == 0 {
        return Some(&[]);
    }
    if p.is_null() {
        return None;
    }
    // SAFETY: the master passes `n` elements at `p` (FMI 2.0).
    Some(unsafe { std::slice::from_raw_parts(p, n) })
}

unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> Option<&'a mut [T]> {
    if n == 0 {
        return Some(&mut []);
    }
    if p.is_null() {
        return None;
    }
    // SAFETY: as in `slice`, writable.
    Some(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

fn null_arrays(comp: &mut Component, what: &str) -> Status {
    comp.log(Status::Error, format!("{what}: a null array with nvr > 0"));
    Status::Error
}

/// The path of a `file:` URI (percent-escapes decoded), or the text as a path.
fn path_of_uri(uri: &str) -> PathBuf {
    let rest = uri
        .strip_prefix("file://localhost")
        .or_else(|| uri.strip_prefix("file://"))
        .or_else(|| uri.strip_prefix("file:"))
        .unwrap_or(uri);
    let bytes = rest.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%'
            && i + 2 < bytes.len()
            && let Ok(v) = u8::from_str_radix(
                std::str::from_utf8(&bytes[i + 1..i + 3]).unwrap_or("zz"),
                16,
            )
        {
            out.push(v);
            i += 3;
            continue;
        }
        out.push(bytes[i]);
        i += 1;
    }
    let mut s = String::from_utf8_lossy(&out).into_owned();
    // Windows: file:///C:/dir -> C:/dir.
    if cfg!(windows) && s.starts_with('/') && s.as_bytes().get(2) == Some(&b':') {
        s.remove(0);
    }
    PathBuf::from(s)
}

unsafe fn text_of<'a>(p: *const c_char) -> Option<&'a str> {
    if p.is_null() {
        return None;
    }
    // SAFETY: a NUL-terminated string from the master.
    unsafe { CStr::from_ptr(p) }.to_str().ok()
}

// ---------------------------------------------------------------------------------
// Inquiry and logging.

/// `fmi2GetTypesPlatform`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

/// `fmi2GetVersion`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

/// `fmi2SetDebugLogging`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: *mut c_void,
    logging_on: c_int,
    n_categories: usize,
    categories: *const *const c_char,
) -> Fmi2Status {
    // SAFETY: the master's array of n_categories strings.
    let cats = unsafe { slice(categories, n_categories) };
    unsafe {
        with(c, "fmi2SetDebugLogging", |comp| {
            comp.logging_on = logging_on != 0;
            let Some(cats) = cats else {
                return null_arrays(comp, "fmi2SetDebugLogging");
            };
            let known: Vec<&str> = agvlab::fmu::description::LOG_CATEGORIES
                .iter()
                .map(|(n, _)| *n)
                .collect();
            let mut status = Status::Ok;
            for &p in cats {
                // Each a NUL-terminated string (inside the unsafe block above).
                let name = text_of(p).unwrap_or("");
                if !known.contains(&name) {
                    comp.log(
                        Status::Warning,
                        format!(
                            "fmi2SetDebugLogging: no log category {name:?} (this FMU's: {})",
                            known.join(", ")
                        ),
                    );
                    status = Status::Warning;
                }
            }
            status
        })
    }
}

// ---------------------------------------------------------------------------------
// Creation and destruction.

/// `fmi2Instantiate`: reads the unit from `resources/`, checks the GUID.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: *const c_char,
    fmu_type: c_int,
    fmu_guid: *const c_char,
    fmu_resource_location: *const c_char,
    functions: *const CallbackFunctions,
    _visible: c_int,
    logging_on: c_int,
) -> *mut c_void {
    if functions.is_null() {
        return std::ptr::null_mut();
    }
    // SAFETY: the master's callback record, non-null.
    let cb = unsafe { &*functions };
    let (logger, env) = (cb.logger, cb.component_environment);
    // SAFETY: NUL-terminated strings from the master (or null).
    let name = unsafe { text_of(instance_name) }
        .unwrap_or("agvlab")
        .to_owned();
    let cname = c_text(&name);
    let fail = |message: String| {
        // SAFETY: the master's logger.
        unsafe {
            log_with(
                logger,
                env,
                &cname,
                Status::Error,
                &format!("fmi2Instantiate: {message}"),
            )
        };
        std::ptr::null_mut()
    };
    let made = catch_unwind(AssertUnwindSafe(|| -> Result<Component, String> {
        if fmu_type != FMI2_COSIMULATION {
            return Err(format!(
                "fmuType = {fmu_type}: this FMU is co-simulation only (fmi2CoSimulation = 1)"
            ));
        }
        // SAFETY: as above.
        let guid = unsafe { text_of(fmu_guid) }.ok_or("fmuGUID is null or not UTF-8")?;
        let location = unsafe { text_of(fmu_resource_location) }
            .ok_or("fmuResourceLocation is null or not UTF-8")?;
        let resources = path_of_uri(location);
        let def = Definition::load(&resources).map_err(|e| e.0)?;
        def.check_guid(guid)?;
        let mut instance = Instance::new(Arc::new(def));
        instance.note(format!(
            "instantiated from {} ({} variables)",
            resources.display(),
            instance.definition().variables().len()
        ));
        Ok(Component {
            name: cname.clone(),
            logger,
            environment: env,
            allocate: cb.allocate_memory,
            free: cb.free_memory,
            logging_on: logging_on != 0,
            instance,
            broken: None,
        })
    }));
    match made {
        Ok(Ok(mut comp)) => {
            comp.flush();
            let (allocate, free) = (comp.allocate, comp.free);
            new_handle(COMPONENT_TAG, comp, allocate, free).cast()
        }
        Ok(Err(message)) => fail(message),
        Err(p) => fail(format!(
            "internal error (a bug in agvlab): {}",
            panic_text(&*p)
        )),
    }
}

/// `fmi2FreeInstance`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2FreeInstance(c: *mut c_void) {
    // SAFETY: checked by `component`.
    if let Some(comp) = unsafe { component(c) } {
        let free = comp.free;
        let _ = catch_unwind(AssertUnwindSafe(|| {
            // SAFETY: a live component record of ours.
            unsafe { free_handle(c.cast::<Handle<Component>>(), free) };
        }));
    }
}

// ---------------------------------------------------------------------------------
// Initialization, termination, reset.

/// `fmi2SetupExperiment`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: *mut c_void,
    _tolerance_defined: c_int,
    _tolerance: f64,
    start_time: f64,
    _stop_time_defined: c_int,
    _stop_time: f64,
) -> Fmi2Status {
    unsafe {
        with(c, "fmi2SetupExperiment", |comp| {
            comp.instance.setup_experiment(start_time)
        })
    }
}

/// `fmi2EnterInitializationMode`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: *mut c_void) -> Fmi2Status {
    unsafe {
        with(c, "fmi2EnterInitializationMode", |comp| {
            comp.instance.enter_initialization()
        })
    }
}

/// `fmi2ExitInitializationMode`: the plant is built here.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: *mut c_void) -> Fmi2Status {
    unsafe {
        with(c, "fmi2ExitInitializationMode", |comp| {
            comp.instance.exit_initialization()
        })
    }
}

/// `fmi2Terminate`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Terminate(c: *mut c_void) -> Fmi2Status {
    unsafe { with(c, "fmi2Terminate", |comp| comp.instance.terminate()) }
}

/// `fmi2Reset`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Reset(c: *mut c_void) -> Fmi2Status {
    unsafe {
        with(c, "fmi2Reset", |comp| {
            comp.instance.reset();
            Status::Ok
        })
    }
}

// ---------------------------------------------------------------------------------
// Getting and setting values.

/// `fmi2GetReal`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetReal(
    c: *mut c_void,
    vr: *const c_uint,
    nvr: usize,
    value: *mut f64,
) -> Fmi2Status {
    unsafe {
        let (vrs, out) = (slice(vr, nvr), slice_mut(value, nvr));
        with(c, "fmi2GetReal", |comp| {
            let (Some(vrs), Some(out)) = (vrs, out) else {
                return null_arrays(comp, "fmi2GetReal");
            };
            let mut status = Status::Ok;
            for (&r, o) in vrs.iter().zip(out.iter_mut()) {
                match comp.instance.get_real(r) {
                    Ok(v) => *o = v,
                    Err(s) => status = status.max(s),
                }
            }
            status
        })
    }
}

/// `fmi2GetInteger`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetInteger(
    c: *mut c_void,
    vr: *const c_uint,
    nvr: usize,
    value: *mut c_int,
) -> Fmi2Status {
    unsafe {
        let (vrs, out) = (slice(vr, nvr), slice_mut(value, nvr));
        with(c, "fmi2GetInteger", |comp| {
            let (Some(vrs), Some(out)) = (vrs, out) else {
                return null_arrays(comp, "fmi2GetInteger");
            };
            let mut status = Status::Ok;
            for (&r, o) in vrs.iter().zip(out.iter_mut()) {
                match comp.instance.get_integer(r) {
                    Ok(v) => *o = v,
                    Err(s) => status = status.max(s),
                }
            }
            status
        })
    }
}

/// `fmi2SetReal`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetReal(
    c: *mut c_void,
    vr: *const c_uint,
    nvr: usize,
    value: *const f64,
) -> Fmi2Status {
    unsafe {
        let (vrs, vals) = (slice(vr, nvr), slice(value, nvr));
        with(c, "fmi2SetReal", |comp| {
            let (Some(vrs), Some(vals)) = (vrs, vals) else {
                return null_arrays(comp, "fmi2SetReal");
            };
            vrs.iter()
                .zip(vals)
                .map(|(&r, &v)| comp.instance.set_real(r, v))
                .max()
                .unwrap_or(Status::Ok)
        })
    }
}

/// `fmi2SetInteger`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetInteger(
    c: *mut c_void,
    vr: *const c_uint,
    nvr: usize,
    value: *const c_int,
) -> Fmi2Status {
    unsafe {
        let (vrs, vals) = (slice(vr, nvr), slice(value, nvr));
        with(c, "fmi2SetInteger", |comp| {
            let (Some(vrs), Some(vals)) = (vrs, vals) else {
                return null_arrays(comp, "fmi2SetInteger");
            };
            vrs.iter()
                .zip(vals)
                .map(|(&r, &v)| comp.instance.set_integer(r, v))
                .max()
                .unwrap_or(Status::Ok)
        })
    }
}

/// A call for a type this FMU has no variables of.
unsafe fn no_variables(c: *mut c_void, what: &str, ty: &str, nvr: usize) -> Fmi2Status {
    unsafe {
        with(c, what, |comp| {
            if nvr == 0 {
                return Status::Ok;
            }
            comp.log(
                Status::Error,
                format!("{what}: this FMU has no {ty} variables"),
            );
            Status::Error
        })
    }
}

/// `fmi2GetBoolean` (no Boolean variables).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: *mut c_void,
    _vr: *const c_uint,
    nvr: usize,
    _value: *mut c_int,
) -> Fmi2Status {
    unsafe { no_variables(c, "fmi2GetBoolean", "Boolean", nvr) }
}

/// `fmi2SetBoolean` (no Boolean variables).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: *mut c_void,
    _vr: *const c_uint,
    nvr: usize,
    _value: *const c_int,
) -> Fmi2Status {
    unsafe { no_variables(c, "fmi2SetBoolean", "Boolean", nvr) }
}

/// `fmi2GetString` (no String variables).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetString(
    c: *mut c_void,
    _vr: *const c_uint,
    nvr: usize,
    _value: *mut *const c_char,
) -> Fmi2Status {
    unsafe { no_variables(c, "fmi2GetString", "String", nvr) }
}

/// `fmi2SetString` (no String variables).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetString(
    c: *mut c_void,
    _vr: *const c_uint,
    nvr: usize,
    _value: *const *const c_char,
) -> Fmi2Status {
    unsafe { no_variables(c, "fmi2SetString", "String", nvr) }
}

// ---------------------------------------------------------------------------------
// Saved states (canGetAndSetFMUstate = true; not serializable).

/// The saved state behind `s`, if it is one of ours.
unsafe fn state<'a>(s: *mut c_void) -> Option<&'a Instance> {
    let h = s.cast::<Handle<Instance>>();
    if h.is_null() || h.align_offset(std::mem::align_of::<Handle<Instance>>()) != 0 {
        return None;
    }
    // SAFETY: non-null and aligned; the tag tells a saved state of ours.
    unsafe {
        if (*h).tag != STATE_TAG || (*h).inner.is_null() {
            return None;
        }
        Some(&*(*h).inner)
    }
}

/// `fmi2GetFMUstate`: a copy of the whole instance (plant, inputs, clock); into
/// `*state` when it already holds one.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetFMUstate(c: *mut c_void, s: *mut *mut c_void) -> Fmi2Status {
    unsafe {
        with(c, "fmi2GetFMUstate", |comp| {
            if s.is_null() {
                comp.log(Status::Error, "fmi2GetFMUstate: FMUstate is null".into());
                return Status::Error;
            }
            let copy = comp.instance.clone();
            let existing = *s;
            if !existing.is_null() {
                let h = existing.cast::<Handle<Instance>>();
                if state(existing).is_none() {
                    comp.log(
                        Status::Error,
                        "fmi2GetFMUstate: *FMUstate is not a state of this FMU".into(),
                    );
                    return Status::Error;
                }
                drop(Box::from_raw((*h).inner));
                (*h).inner = Box::into_raw(Box::new(copy));
            } else {
                *s = new_handle(STATE_TAG, copy, comp.allocate, comp.free).cast();
            }
            comp.instance
                .note(format!("state saved at t = {} s", comp.instance.time()));
            Status::Ok
        })
    }
}

/// `fmi2SetFMUstate`: the instance continues from the saved state, bit for bit as the
/// original did.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetFMUstate(c: *mut c_void, s: *mut c_void) -> Fmi2Status {
    unsafe {
        with(c, "fmi2SetFMUstate", |comp| {
            let Some(saved) = state(s) else {
                comp.log(
                    Status::Error,
                    "fmi2SetFMUstate: not a state of this FMU".into(),
                );
                return Status::Error;
            };
            let status = comp.instance.restore(saved);
            comp.instance
                .note(format!("state restored at t = {} s", comp.instance.time()));
            status
        })
    }
}

/// `fmi2FreeFMUstate`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2FreeFMUstate(c: *mut c_void, s: *mut *mut c_void) -> Fmi2Status {
    unsafe {
        with(c, "fmi2FreeFMUstate", |comp| {
            if s.is_null() || (*s).is_null() {
                return Status::Ok;
            }
            if state(*s).is_none() {
                comp.log(
                    Status::Error,
                    "fmi2FreeFMUstate: not a state of this FMU".into(),
                );
                return Status::Error;
            }
            free_handle((*s).cast::<Handle<Instance>>(), comp.free);
            *s = std::ptr::null_mut();
            Status::Ok
        })
    }
}

/// A capability this FMU does not declare.
unsafe fn unsupported(c: *mut c_void, what: &str, why: &str) -> Fmi2Status {
    unsafe {
        with(c, what, |comp| {
            comp.log(Status::Error, format!("{what}: {why}"));
            Status::Error
        })
    }
}

/// `fmi2SerializedFMUstateSize` (canSerializeFMUstate = false).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: *mut c_void,
    _s: *mut c_void,
    _size: *mut usize,
) -> Fmi2Status {
    unsafe {
        unsupported(
            c,
            "fmi2SerializedFMUstateSize",
            "states are not serializable (canSerializeFMUstate = false)",
        )
    }
}

/// `fmi2SerializeFMUstate` (canSerializeFMUstate = false).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: *mut c_void,
    _s: *mut c_void,
    _bytes: *mut c_char,
    _size: usize,
) -> Fmi2Status {
    unsafe {
        unsupported(
            c,
            "fmi2SerializeFMUstate",
            "states are not serializable (canSerializeFMUstate = false)",
        )
    }
}

/// `fmi2DeSerializeFMUstate` (canSerializeFMUstate = false).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: *mut c_void,
    _bytes: *const c_char,
    _size: usize,
    _s: *mut *mut c_void,
) -> Fmi2Status {
    unsafe {
        unsupported(
            c,
            "fmi2DeSerializeFMUstate",
            "states are not serializable (canSerializeFMUstate = false)",
        )
    }
}

/// `fmi2GetDirectionalDerivative` (providesDirectionalDerivative = false).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: *mut c_void,
    _unknown: *const c_uint,
    _n_unknown: usize,
    _known: *const c_uint,
    _n_known: usize,
    _dv_known: *const f64,
    _dv_unknown: *mut f64,
) -> Fmi2Status {
    unsafe {
        unsupported(
            c,
            "fmi2GetDirectionalDerivative",
            "no directional derivatives (providesDirectionalDerivative = false); agvlab linearize gives the design model's Jacobians",
        )
    }
}

// ---------------------------------------------------------------------------------
// Co-simulation.

/// `fmi2SetRealInputDerivatives` (canInterpolateInputs = false).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: *mut c_void,
    _vr: *const c_uint,
    _nvr: usize,
    _order: *const c_int,
    _value: *const f64,
) -> Fmi2Status {
    unsafe {
        unsupported(
            c,
            "fmi2SetRealInputDerivatives",
            "inputs are held over a step (canInterpolateInputs = false)",
        )
    }
}

/// `fmi2GetRealOutputDerivatives` (maxOutputDerivativeOrder = 0).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: *mut c_void,
    _vr: *const c_uint,
    _nvr: usize,
    _order: *const c_int,
    _value: *mut f64,
) -> Fmi2Status {
    unsafe {
        unsupported(
            c,
            "fmi2GetRealOutputDerivatives",
            "no output derivatives (maxOutputDerivativeOrder = 0)",
        )
    }
}

/// `fmi2DoStep`: whole physics steps with the inputs held.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2DoStep(
    c: *mut c_void,
    current_communication_point: f64,
    communication_step_size: f64,
    _no_set_fmu_state_prior_to_current_point: c_int,
) -> Fmi2Status {
    unsafe {
        with(c, "fmi2DoStep", |comp| {
            comp.instance
                .do_step(current_communication_point, communication_step_size)
        })
    }
}

/// `fmi2CancelStep` (steps are synchronous).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2CancelStep(c: *mut c_void) -> Fmi2Status {
    unsafe {
        unsupported(
            c,
            "fmi2CancelStep",
            "steps are synchronous (canRunAsynchronuously = false)",
        )
    }
}

/// `fmi2GetStatus` (steps are synchronous: no pending status).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetStatus(
    c: *mut c_void,
    _kind: c_int,
    _value: *mut Fmi2Status,
) -> Fmi2Status {
    unsafe {
        unsupported(
            c,
            "fmi2GetStatus",
            "steps are synchronous: there is no pending step status",
        )
    }
}

/// `fmi2GetRealStatus`: `fmi2LastSuccessfulTime`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetRealStatus(
    c: *mut c_void,
    kind: c_int,
    value: *mut f64,
) -> Fmi2Status {
    unsafe {
        with(c, "fmi2GetRealStatus", |comp| {
            if kind != FMI2_LAST_SUCCESSFUL_TIME || value.is_null() {
                comp.log(Status::Error, format!("fmi2GetRealStatus: kind {kind} (only fmi2LastSuccessfulTime = 2, with a non-null value)"));
                return Status::Error;
            }
            *value = comp.instance.time();
            Status::Ok
        })
    }
}

/// `fmi2GetIntegerStatus` (none).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetIntegerStatus(
    c: *mut c_void,
    _kind: c_int,
    _value: *mut c_int,
) -> Fmi2Status {
    unsafe { unsupported(c, "fmi2GetIntegerStatus", "no integer status") }
}

/// `fmi2GetBooleanStatus`: `fmi2Terminated` (the plant ended in a step).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: *mut c_void,
    kind: c_int,
    value: *mut c_int,
) -> Fmi2Status {
    unsafe {
        with(c, "fmi2GetBooleanStatus", |comp| {
            if kind != FMI2_TERMINATED || value.is_null() {
                comp.log(Status::Error, format!("fmi2GetBooleanStatus: kind {kind} (only fmi2Terminated = 3, with a non-null value)"));
                return Status::Error;
            }
            *value = c_int::from(comp.instance.has_ended());
            Status::Ok
        })
    }
}

/// `fmi2GetStringStatus` (none).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetStringStatus(
    c: *mut c_void,
    _kind: c_int,
    _value: *mut *const c_char,
) -> Fmi2Status {
    unsafe { unsupported(c, "fmi2GetStringStatus", "no string status") }
}

#[cfg(test)]
mod tests {
    use super::path_of_uri;
    use std::path::PathBuf;

    #[test]
    fn resource_uris_become_paths() {
        assert_eq!(
            path_of_uri("file:///tmp/a%20b/resources"),
            PathBuf::from("/tmp/a b/resources")
        );
        assert_eq!(
            path_of_uri("file:/tmp/x/resources/"),
            PathBuf::from("/tmp/x/resources/")
        );
        assert_eq!(
            path_of_uri("file://localhost/tmp/x"),
            PathBuf::from("/tmp/x")
        );
        assert_eq!(path_of_uri("/plain/path"), PathBuf::from("/plain/path"));
    }
}
