//! Mutation fuzzing of every shipped input file (deterministic: the mutations are
//! enumerated, not drawn).
//!
//! Every shipped vehicle, world and sweep file is mutated one thing at a time: every
//! number to 0, −1, −0.0, 1e-12, 1e9, 1e308, ±inf and NaN; integers to floats and floats
//! to integers; strings to unknown variants, empty, or a number; arrays to the wrong
//! length, empty, or nested, and their first entry to each number above; tables
//! removed or repeated; keys repeated. Each case is loaded and, when it loads, run in
//! process for a short while on the design-model plant. Every case must end one of
//! three ways: rejected with a located message (the file, its line, the key), a
//! completed run, or a classified outcome — never a panic, an `internal_error`, a hang,
//! or a NaN/inf in the summary. The counts of each ending are printed.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crate::common::root;
use agvlab::files::SpecError;
use agvlab::reference::PathKind;
use agvlab::sim::setup::{ControllerChoice, EstimatorChoice, PlantChoice, Scenario};
use toml::Value;

/// Simulated seconds of each run (the design-model plant).
pub(super) const RUN_S: f64 = 3.0;
/// A case taking longer than this is a hang.
pub(super) const HANG_S: u64 = 120;

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Kind {
    Vehicle,
    World,
    Sweep,
}

struct Case {
    kind: Kind,
    /// The shipped file it mutates.
    base: PathBuf,
    /// What was mutated.
    label: String,
    /// The mutated text.
    text: String,
}

#[derive(Debug, Clone)]
enum Ending {
    Rejected,
    Completed,
    Classified(String),
    /// A contract violation, with what happened.
    Bad(String),
}

fn toml_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .expect("dir")
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v
}

#[derive(Debug, Clone)]
enum Seg {
    Key(String),
    Index(usize),
}

fn path_text(path: &[Seg]) -> String {
    let mut s = String::new();
    for seg in path {
        match seg {
            Seg::Key(k) => {
                if !s.is_empty() {
                    s.push('.');
                }
                s.push_str(k);
            }
            Seg::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    s
}

/// Every value's path in the document, depth first (tables and arrays included).
fn leaves(v: &Value, path: &mut Vec<Seg>, out: &mut Vec<(Vec<Seg>, Value)>) {
    match v {
        Value::Table(t) => {
            for (k, child) in t {
                path.push(Seg::Key(k.clone()));
                out.push((path.clone(), child.clone()));
                // Arrays of numbers and strings are leaves with their own mutations;
                // arrays of tables are walked.
                let walk = match child {
                    Value::Table(_) => true,
                    Value::Array(a) => a.iter().all(Value::is_table),
                    _ => false,
                };
                if walk {
                    leaves(child, path, out);
                }
                path.pop();
            }
        }
        Value::Array(a) => {
            for (i, child) in a.iter().enumerate() {
                path.push(Seg::Index(i));
                if child.is_table() {
                    leaves(child, path, out);
                }
                path.pop();
            }
        }
        _ => {}
    }
}

/// The document with the value at `path` replaced (`None`: removed).
fn edit(doc: &Value, path: &[Seg], new: Option<Value>) -> Value {
    let mut doc = doc.clone();
    let mut cur = &mut doc;
    for (i, seg) in path.iter().enumerate() {
        let last = i + 1 == path.len();
        match (seg, cur) {
            (Seg::Key(k), Value::Table(t)) => {
                if last {
                    match &new {
                        Some(v) => {
                            t.insert(k.clone(), v.clone());
                        }
                        None => {
                            t.remove(k);
                        }
                    }
                    return doc;
                }
                cur = t.get_mut(k).expect("path exists");
            }
            (Seg::Index(j), Value::Array(a)) => {
                if last {
                    match &new {
                        Some(v) => a[*j] = v.clone(),
                        None => {
                            a.remove(*j);
                        }
                    }
                    return doc;
                }
                cur = &mut a[*j];
            }
            _ => panic!("bad path"),
        }
    }
    doc
}

const NUMBERS: [f64; 9] = [
    0.0,
    -1.0,
    -0.0,
    1e-12,
    1e9,
    1e308,
    f64::INFINITY,
    f64::NEG_INFINITY,
    f64::NAN,
];

/// The mutations of one value: (label, replacement; `None` removes it).
fn mutations_of(v: &Value) -> Vec<(String, Option<Value>)> {
    let mut out: Vec<(String, Option<Value>)> = Vec::new();
    match v {
        Value::Float(x) => {
            for n in NUMBERS {
                out.push((format!("= {n:?}"), Some(Value::Float(n))));
            }
            #[allow(clippy::cast_possible_truncation)]
            if x.is_finite() && x.abs() < 1e15 {
                out.push((
                    "float to integer".into(),
                    Some(Value::Integer(x.round() as i64)),
                ));
            }
        }
        Value::Integer(i) => {
            for n in [0, -1, 1_000_000_000, i64::MAX, i64::MIN] {
                out.push((format!("= {n}"), Some(Value::Integer(n))));
            }
            #[allow(clippy::cast_precision_loss)]
            out.push(("integer to float".into(), Some(Value::Float(*i as f64))));
            for n in [1e308, f64::NAN] {
                out.push((format!("= {n:?}"), Some(Value::Float(n))));
            }
        }
        Value::String(_) => {
            out.push((
                "unknown variant".into(),
                Some(Value::String("no_such_thing".into())),
            ));
            out.push(("empty string".into(), Some(Value::String(String::new()))));
            out.push(("string to number".into(), Some(Value::Float(1.0))));
        }
        Value::Boolean(b) => out.push(("flipped".into(), Some(Value::Boolean(!b)))),
        Value::Array(a) if !a.iter().all(Value::is_table) || a.is_empty() => {
            if let Some(last) = a.last() {
                let mut longer = a.clone();
                longer.push(last.clone());
                out.push(("array one longer".into(), Some(Value::Array(longer))));
            }
            if a.len() > 1 {
                let mut shorter = a.clone();
                shorter.pop();
                out.push(("array one shorter".into(), Some(Value::Array(shorter))));
            }
            out.push(("empty array".into(), Some(Value::Array(Vec::new()))));
            out.push(("nested array".into(), Some(Value::Array(vec![v.clone()]))));
            if let Some(first) = a.first() {
                let replacements: Vec<(String, Value)> = match first {
                    Value::Float(_) | Value::Integer(_) => NUMBERS
                        .iter()
                        .map(|n| (format!("[0] = {n:?}"), Value::Float(*n)))
                        .collect(),
                    Value::String(_) => {
                        vec![("[0] unknown".into(), Value::String("no_such_thing".into()))]
                    }
                    _ => Vec::new(),
                };
                for (label, r) in replacements {
                    let mut b = a.clone();
                    b[0] = r;
                    out.push((label, Some(Value::Array(b))));
                }
            }
            out.push(("removed".into(), None));
        }
        // Tables and arrays of tables: removed.
        _ => out.push(("removed".into(), None)),
    }
    out
}

/// Values at the two ends of the key's documented range: legal, extreme, and run.
fn bounds_of(path: &[Seg], v: &Value) -> Vec<(String, Option<Value>)> {
    use agvlab::files::params::{Rule, lookup};
    let keys: Vec<&str> = path
        .iter()
        .filter_map(|s| match s {
            Seg::Key(k) => Some(k.as_str()),
            Seg::Index(_) => None,
        })
        .collect();
    let Some((key, table)) = keys.split_last() else {
        return Vec::new();
    };
    let Some(param) = lookup(&table.join("."), key) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    match (param.rule, v) {
        (Rule::Range(lo, hi), Value::Float(_)) if lo.is_finite() && hi.is_finite() => {
            for b in [lo, hi] {
                out.push((format!("= {b:?} (range bound)"), Some(Value::Float(b))));
            }
        }
        (Rule::List(lo, hi, _), Value::Array(a))
            if lo.is_finite() && hi.is_finite() && a.first().is_some_and(Value::is_float) =>
        {
            for b in [lo, hi] {
                let mut e = a.clone();
                e[0] = Value::Float(b);
                out.push((format!("[0] = {b:?} (range bound)"), Some(Value::Array(e))));
            }
        }
        _ => {}
    }
    out
}

/// Text-level mutations TOML values cannot express: a key or a table header repeated.
fn text_mutations(text: &str) -> Vec<(String, String)> {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        let t = line.trim();
        if t.starts_with('#') || t.is_empty() {
            continue;
        }
        if t.starts_with("[[") {
            // An array-of-tables entry repeated (legal: one entry more).
            let end = (i + 1..lines.len())
                .find(|&j| lines[j].trim_start().starts_with('['))
                .unwrap_or(lines.len());
            let mut v: Vec<&str> = lines.clone();
            let block: Vec<&str> = lines[i..end].to_vec();
            v.extend(block);
            out.push((
                format!("line {}: entry repeated", i + 1),
                v.join("\n") + "\n",
            ));
        } else if t.starts_with('[') {
            let mut v = lines.clone();
            v.push(t);
            out.push((
                format!("line {}: table repeated", i + 1),
                v.join("\n") + "\n",
            ));
        } else if t.contains('=') {
            let mut v = lines.clone();
            v.insert(i + 1, line);
            out.push((format!("line {}: key repeated", i + 1), v.join("\n") + "\n"));
        }
    }
    out
}

/// How many cases the shipped files give (the docs quote it).
pub(super) fn case_count() -> usize {
    cases().len()
}

fn cases() -> Vec<Case> {
    let mut files: Vec<(Kind, PathBuf)> = Vec::new();
    for p in toml_files(&root().join("vehicles")) {
        files.push((Kind::Vehicle, p));
    }
    for p in toml_files(&root().join("worlds")) {
        files.push((Kind::World, p));
    }
    for p in toml_files(&root().join("worlds/sweeps")) {
        files.push((Kind::Sweep, p));
    }
    let mut out = Vec::new();
    for (kind, base) in files {
        let text = std::fs::read_to_string(&base).expect("shipped file");
        let doc: Value = toml::from_str(&text).expect("shipped files parse");
        let mut all = Vec::new();
        leaves(&doc, &mut Vec::new(), &mut all);
        for (path, value) in &all {
            let mut muts = mutations_of(value);
            muts.extend(bounds_of(path, value));
            for (what, new) in muts {
                let mutated = edit(&doc, path, new);
                out.push(Case {
                    kind,
                    base: base.clone(),
                    label: format!("{} {what}", path_text(path)),
                    text: toml::to_string(&mutated).expect("serializable"),
                });
            }
        }
        for (label, text) in text_mutations(&text) {
            out.push(Case {
                kind,
                base: base.clone(),
                label,
                text,
            });
        }
    }
    out
}

/// Any NaN or infinity in a summary: a serializer that visits every number (JSON
/// would print them as `null`, indistinguishable from a field that is absent by design).
mod finite {
    use serde::ser::{self, Serialize};

    #[derive(Debug)]
    pub struct Error(String);
    impl std::fmt::Display for Error {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str(&self.0)
        }
    }
    impl std::error::Error for Error {}
    impl ser::Error for Error {
        fn custom<T: std::fmt::Display>(msg: T) -> Self {
            Self(msg.to_string())
        }
    }

    /// Collects the paths of non-finite numbers.
    pub struct Finder {
        pub path: Vec<String>,
        pub found: Vec<String>,
    }

    type R = Result<(), Error>;

    impl Finder {
        fn float(&mut self, v: f64) -> R {
            if !v.is_finite() {
                self.found.push(format!("{} = {v}", self.path.join(".")));
            }
            Ok(())
        }
        fn nested<T: ?Sized + Serialize>(&mut self, name: String, v: &T) -> R {
            self.path.push(name);
            let r = v.serialize(&mut *self);
            self.path.pop();
            r
        }
    }

    macro_rules! ok {
        ($($f:ident: $t:ty),*) => { $(fn $f(self, _v: $t) -> R { Ok(()) })* };
    }

    impl<'a> ser::Serializer for &'a mut Finder {
        type Ok = ();
        type Error = Error;
        type SerializeSeq = Seq<'a>;
        type SerializeTuple = Seq<'a>;
        type SerializeTupleStruct = Seq<'a>;
        type SerializeTupleVariant = Seq<'a>;
        type SerializeMap = Seq<'a>;
        type SerializeStruct = Seq<'a>;
        type SerializeStructVariant = Seq<'a>;
        ok!(serialize_bool: bool, serialize_i8: i8, serialize_i16: i16, serialize_i32: i32,
            serialize_i64: i64, serialize_u8: u8, serialize_u16: u16, serialize_u32: u32,
            serialize_u64: u64, serialize_char: char, serialize_str: &str,
            serialize_bytes: &[u8], serialize_unit_struct: &'static str);
        fn serialize_f32(self, v: f32) -> R {
            self.float(f64::from(v))
        }
        fn serialize_f64(self, v: f64) -> R {
            self.float(v)
        }
        fn serialize_none(self) -> R {
            Ok(())
        }
        fn serialize_some<T: ?Sized + Serialize>(self, v: &T) -> R {
            v.serialize(self)
        }
        fn serialize_unit(self) -> R {
            Ok(())
        }
        fn serialize_unit_variant(self, _: &'static str, _: u32, _: &'static str) -> R {
            Ok(())
        }
        fn serialize_newtype_struct<T: ?Sized + Serialize>(self, _: &'static str, v: &T) -> R {
            v.serialize(self)
        }
        fn serialize_newtype_variant<T: ?Sized + Serialize>(
            self,
            _: &'static str,
            _: u32,
            variant: &'static str,
            v: &T,
        ) -> R {
            self.nested(variant.to_owned(), v)
        }
        fn serialize_seq(self, _: Option<usize>) -> Result<Seq<'a>, Error> {
            Ok(Seq { f: self, i: 0 })
        }
        fn serialize_tuple(self, _: usize) -> Result<Seq<'a>, Error> {
            Ok(Seq { f: self, i: 0 })
        }
        fn serialize_tuple_struct(self, _: &'static str, _: usize) -> Result<Seq<'a>, Error> {
            Ok(Seq { f: self, i: 0 })
        }
        fn serialize_tuple_variant(
            self,
            _: &'static str,
            _: u32,
            _: &'static str,
            _: usize,
        ) -> Result<Seq<'a>, Error> {
            Ok(Seq { f: self, i: 0 })
        }
        fn serialize_map(self, _: Option<usize>) -> Result<Seq<'a>, Error> {
            Ok(Seq { f: self, i: 0 })
        }
        fn serialize_struct(self, _: &'static str, _: usize) -> Result<Seq<'a>, Error> {
            Ok(Seq { f: self, i: 0 })
        }
        fn serialize_struct_variant(
            self,
            _: &'static str,
            _: u32,
            _: &'static str,
            _: usize,
        ) -> Result<Seq<'a>, Error> {
            Ok(Seq { f: self, i: 0 })
        }
    }

    pub struct Seq<'a> {
        f: &'a mut Finder,
        i: usize,
    }

    impl Seq<'_> {
        fn element<T: ?Sized + Serialize>(&mut self, v: &T) -> R {
            let i = self.i;
            self.i += 1;
            self.f.nested(format!("[{i}]"), v)
        }
    }

    macro_rules! seq {
        ($($tr:ident :: $m:ident),*) => {$(
            impl ser::$tr for Seq<'_> {
                type Ok = ();
                type Error = Error;
                fn $m<T: ?Sized + Serialize>(&mut self, v: &T) -> R {
                    self.element(v)
                }
                fn end(self) -> R {
                    Ok(())
                }
            }
        )*};
    }
    seq!(
        SerializeSeq::serialize_element,
        SerializeTuple::serialize_element,
        SerializeTupleStruct::serialize_field,
        SerializeTupleVariant::serialize_field
    );

    impl ser::SerializeMap for Seq<'_> {
        type Ok = ();
        type Error = Error;
        fn serialize_key<T: ?Sized + Serialize>(&mut self, _: &T) -> R {
            Ok(())
        }
        fn serialize_value<T: ?Sized + Serialize>(&mut self, v: &T) -> R {
            self.element(v)
        }
        fn end(self) -> R {
            Ok(())
        }
    }

    impl ser::SerializeStruct for Seq<'_> {
        type Ok = ();
        type Error = Error;
        fn serialize_field<T: ?Sized + Serialize>(&mut self, key: &'static str, v: &T) -> R {
            self.f.nested(key.to_owned(), v)
        }
        fn end(self) -> R {
            Ok(())
        }
    }

    impl ser::SerializeStructVariant for Seq<'_> {
        type Ok = ();
        type Error = Error;
        fn serialize_field<T: ?Sized + Serialize>(&mut self, key: &'static str, v: &T) -> R {
            self.f.nested(key.to_owned(), v)
        }
        fn end(self) -> R {
            Ok(())
        }
    }
}

fn summary_problems<T: serde::Serialize>(summary: &T) -> Vec<String> {
    let mut f = finite::Finder {
        path: vec!["summary".to_owned()],
        found: Vec::new(),
    };
    if let Err(e) = summary.serialize(&mut f) {
        f.found.push(format!("does not serialize: {e}"));
    }
    f.found
}

/// Runs a loaded scenario briefly on the design-model plant.
fn run_short(mut s: Scenario) -> Ending {
    s.run.plant = PlantChoice::Model;
    s.world.world.duration_s = s.world.world.duration_s.min(RUN_S);
    // Either loop (flatness runs the velocity loop).
    let (kind, problems) = match agvlab::sim::run(&s) {
        Ok(r) => (r.summary.outcome().kind(), summary_problems(&r.summary)),
        Err(e) => return Ending::Bad(format!("loaded, but the run refused: {e}")),
    };
    if !problems.is_empty() {
        return Ending::Bad(format!("{kind}: non-finite {}", problems.join(", ")));
    }
    match kind {
        "completed" => Ending::Completed,
        "internal_error" => Ending::Bad("internal_error".into()),
        k => Ending::Classified(k.to_owned()),
    }
}

/// A rejection must name the file and the line (and the key, for invalid values).
fn located(e: &SpecError, file: &Path) -> Result<(), String> {
    let msg = e.to_string();
    let name = file.display().to_string();
    match e {
        SpecError::Invalid { line, key, .. } => {
            if !msg.contains(&name) {
                Err(format!("message does not name the file: {msg}"))
            } else if line.is_none() {
                Err(format!("message has no line: {msg}"))
            } else if key.is_empty() && !msg.contains("duplicate") && !msg.contains("TOML") {
                Err(format!("message has no key: {msg}"))
            } else {
                Ok(())
            }
        }
        other => Err(format!("not a located error: {other}")),
    }
}

fn scenario_for_world(world: &Path, vehicle: Option<&Path>) -> Result<Scenario, SpecError> {
    let w = agvlab::files::world::WorldSpec::load(world)?;
    let velocity = w.reference.path == PathKind::Velocity;
    let (c, e) = if velocity {
        (ControllerChoice::Flatness, EstimatorChoice::Dfkf)
    } else {
        (ControllerChoice::Hinf, EstimatorChoice::HinfKf)
    };
    Scenario::load(world, vehicle, c, e, PlantChoice::Model, None).map_err(|e| match e {
        agvlab::sim::setup::ScenarioError::Spec(s) => s,
        agvlab::sim::setup::ScenarioError::Unavailable(m) => SpecError::Io {
            file: world.to_owned(),
            reason: format!("unavailable: {m}"),
        },
    })
}

/// The world each shipped vehicle is run in.
fn world_of(vehicle: &Path) -> PathBuf {
    let stem = vehicle.file_stem().and_then(|s| s.to_str()).unwrap_or("");
    // The Magic Formula variants run where their linear vehicles do.
    let w = match stem.trim_end_matches("_mf") {
        "truck_trailer" => "truck_setpoint_2",
        "ws4" => "ws4_path_3",
        _ => "car_path_3",
    };
    root().join("worlds").join(format!("{w}.toml"))
}

fn run_case(case: &Case, dir: &Path) -> Ending {
    let name = case
        .base
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let file = dir.join(name);
    std::fs::write(&file, &case.text).expect("write case");
    match case.kind {
        Kind::Vehicle => {
            let world = world_of(&case.base);
            match scenario_for_world(&world, Some(&file)) {
                Ok(s) => run_short(s),
                Err(e) => located(&e, &file).map_or_else(Ending::Bad, |()| Ending::Rejected),
            }
        }
        Kind::World => match scenario_for_world(&file, None) {
            Ok(s) => run_short(s),
            Err(e) => located(&e, &file).map_or_else(Ending::Bad, |()| Ending::Rejected),
        },
        Kind::Sweep => match agvlab::sweep::Sweep::load(&file) {
            Ok(sweep) => {
                // Its first and last cases, briefly.
                let picks: Vec<_> = [sweep.cases.first(), sweep.cases.last()]
                    .into_iter()
                    .flatten()
                    .collect();
                let mut last = Ending::Completed;
                for c in picks {
                    last = run_short(sweep.scenario(c));
                    if matches!(last, Ending::Bad(_)) {
                        return last;
                    }
                }
                last
            }
            Err(agvlab::sweep::SweepError::Spec(e)) => {
                located(&e, &file).map_or_else(Ending::Bad, |()| Ending::Rejected)
            }
            // A sweep whose worlds cannot be used, or that has no case, is an input
            // error that names its file.
            Err(e) => {
                let msg = e.to_string();
                if msg.contains(&file.display().to_string()) || msg.contains("worlds/") {
                    Ending::Rejected
                } else {
                    Ending::Bad(format!("sweep error without its file: {msg}"))
                }
            }
        },
    }
}

/// A worker's current case and when it started (`None`: idle).
type Running = Option<(usize, Instant)>;

#[test]
fn every_mutation_of_every_shipped_file_is_rejected_run_or_classified() {
    let cases = Arc::new(cases());
    let total = cases.len();
    assert!(total >= 3000, "only {total} mutation cases");
    let next = Arc::new(AtomicUsize::new(0));
    let results: Arc<Mutex<Vec<(usize, Ending)>>> = Arc::new(Mutex::new(Vec::new()));
    // Each worker's current case and its start (the watchdog's view).
    let current: Arc<Mutex<Vec<Running>>> = Arc::new(Mutex::new(Vec::new()));
    let workers = std::thread::available_parallelism().map_or(2, usize::from);
    let base = std::env::temp_dir().join(format!("agvlab-fuzz-{}", std::process::id()));
    let mut handles = Vec::new();
    for w in 0..workers {
        current.lock().expect("lock").push(None);
        let (cases, next, results, current) = (
            cases.clone(),
            next.clone(),
            results.clone(),
            current.clone(),
        );
        let dir = base.join(format!("w{w}"));
        // The tire property files the vehicle files name, beside the mutated copies.
        let tires = dir.join("tires");
        std::fs::create_dir_all(&tires).expect("temp dir");
        for e in std::fs::read_dir(root().join("vehicles/tires")).expect("vehicles/tires") {
            let e = e.expect("entry");
            std::fs::copy(e.path(), tires.join(e.file_name())).expect("copy tire file");
        }
        handles.push(std::thread::spawn(move || {
            loop {
                let i = next.fetch_add(1, Ordering::SeqCst);
                if i >= cases.len() {
                    break;
                }
                current.lock().expect("lock")[w] = Some((i, Instant::now()));
                let ending = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    run_case(&cases[i], &dir)
                }))
                .unwrap_or_else(|p| {
                    let why = p
                        .downcast_ref::<&str>()
                        .map(|s| (*s).to_owned())
                        .or_else(|| p.downcast_ref::<String>().cloned())
                        .unwrap_or_default();
                    Ending::Bad(format!("panic: {why}"))
                });
                current.lock().expect("lock")[w] = None;
                results.lock().expect("lock").push((i, ending));
            }
        }));
    }
    // Watchdog: a case running for HANG_S is a hang.
    loop {
        std::thread::sleep(Duration::from_millis(200));
        if handles.iter().all(std::thread::JoinHandle::is_finished) {
            break;
        }
        for (i, start) in current.lock().expect("lock").iter().flatten() {
            if start.elapsed() > Duration::from_secs(HANG_S) {
                let c = &cases[*i];
                panic!(
                    "hang: {} {} ran for over {HANG_S} s",
                    c.base.display(),
                    c.label
                );
            }
        }
    }
    for h in handles {
        h.join().expect("worker");
    }
    let _ = std::fs::remove_dir_all(&base);
    let results = results.lock().expect("lock");
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    let mut per_kind: BTreeMap<(Kind, &str), usize> = BTreeMap::new();
    let mut bad = Vec::new();
    for (i, ending) in results.iter() {
        let c = &cases[*i];
        let key = match ending {
            Ending::Rejected => "rejected".to_owned(),
            Ending::Completed => "completed".to_owned(),
            Ending::Classified(k) => format!("classified {k}"),
            Ending::Bad(why) => {
                bad.push(format!(
                    "{} [{}]: {why}",
                    c.base.strip_prefix(root()).unwrap_or(&c.base).display(),
                    c.label
                ));
                "BAD".to_owned()
            }
        };
        let short = match ending {
            Ending::Rejected => "rejected",
            Ending::Completed => "completed",
            Ending::Classified(_) => "classified",
            Ending::Bad(_) => "bad",
        };
        *counts.entry(key).or_default() += 1;
        *per_kind.entry((c.kind, short)).or_default() += 1;
    }
    println!("{total} mutation cases:");
    for (k, n) in &counts {
        println!("  {k:<36} {n}");
    }
    for ((kind, ending), n) in &per_kind {
        println!("  {kind:?} {ending:<12} {n}");
    }
    assert_eq!(results.len(), total);
    assert!(
        bad.is_empty(),
        "{} cases broke the contract:\n{}",
        bad.len(),
        bad.join("\n")
    );
}

#[test]
fn the_finite_check_sees_nan_and_infinity_inside_nested_values() {
    #[derive(serde::Serialize)]
    struct S {
        a: f64,
        b: Option<Vec<f64>>,
        c: std::collections::BTreeMap<String, f64>,
    }
    let s = S {
        a: 1.0,
        b: Some(vec![0.0, f64::NAN]),
        c: [("x".to_owned(), f64::NEG_INFINITY)].into_iter().collect(),
    };
    let found = summary_problems(&s);
    assert_eq!(found.len(), 2, "{found:?}");
    assert!(
        summary_problems(&S {
            a: 0.0,
            b: None,
            c: BTreeMap::new()
        })
        .is_empty()
    );
}
