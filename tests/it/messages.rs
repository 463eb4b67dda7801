//! Contract: what a user reads when a command fails is a sentence, never Rust's `Debug`
//! form — no `Some(…)`, `None`, `Ok(…)`, `Err(…)`, no field dump (`Foo { a: 1 }`), no
//! `CamelCase {`. Every subcommand of `agvlab` is run with bad arguments or inputs that
//! fail at once (a missing file, a bad value, a bad shard, a bad world or vehicle file,
//! a world the command does not take); each must fail with a message that names what
//! is wrong, and its stderr and stdout must hold none of those forms. So must every bad
//! file of the corpus (`tests/data/bad`) through `run` and `sweep`, and through
//! `agvlab list`, which prints each file's error; and a sweep directory of another
//! shard, refused.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::common::root;

/// Where the forms of Rust's `Debug` are in `text`: `Some(`, `None`, `Ok(`, `Err(`, a
/// field dump (`\w+ \{ \w+:`) and `CamelCase {` (`[A-Z][a-z]+[A-Z]\w* \{`).
fn debug_forms(text: &str) -> Vec<String> {
    let mut found: Vec<String> = ["Some(", "None", "Ok(", "Err("]
        .iter()
        .filter(|f| text.contains(**f))
        .map(|f| (*f).to_owned())
        .collect();
    let word = |c: char| c.is_alphanumeric() || c == '_';
    for (i, _) in text.match_indices(" {") {
        let before: Vec<char> = text[..i].chars().rev().take_while(|c| word(*c)).collect();
        if before.is_empty() {
            continue;
        }
        // The word before ` {`, in order.
        let before: Vec<char> = before.into_iter().rev().collect();
        // A field dump: `name { field:`.
        let after = &text[i + 2..];
        if let Some(rest) = after.strip_prefix(' ') {
            let field: usize = rest
                .chars()
                .take_while(|c| word(*c))
                .map(char::len_utf8)
                .sum();
            if field > 0 && rest[field..].starts_with(':') {
                found.push(format!("a field dump at {:?}", snippet(text, i)));
            }
        }
        // `CamelCase {`: an upper-case letter, lower-case ones, an upper-case one.
        let camel = (0..before.len()).any(|j| {
            let lower = before[j + 1..]
                .iter()
                .take_while(|c| c.is_lowercase())
                .count();
            before[j].is_uppercase()
                && lower > 0
                && before.get(j + 1 + lower).is_some_and(|c| c.is_uppercase())
        });
        if camel {
            found.push(format!("a type name and a brace at {:?}", snippet(text, i)));
        }
    }
    found
}

/// Up to 30 characters each side of byte `i`.
fn snippet(text: &str, i: usize) -> String {
    let start = text[..i].char_indices().rev().nth(29).map_or(0, |(k, _)| k);
    let end = text[i..]
        .char_indices()
        .nth(30)
        .map_or(text.len(), |(k, _)| i + k);
    text[start..end].to_owned()
}

#[test]
fn the_detector_finds_the_debug_forms() {
    for old in [
        "out/s holds shard Some((0, 4)) of this sweep, not None",
        "the run ended: Ok(())",
        "cannot read: Err(\"no such file\")",
        "bad value Limits { lower: 1.0, upper: 2.0 }",
        "the outcome RunResult { .. }",
        "a struct dump SensorSpec {",
    ] {
        assert!(!debug_forms(old).is_empty(), "not found in {old:?}");
    }
    for fine in [
        "worlds/car.toml: [reference] speed_mps = -1: must be > 0",
        "out/s holds shard 0/4 of this sweep, not all cases; use another --out",
        "print one JSON object or {\"error\": …}",
        "world/trajectory/{truth,estimate}",
        "invalid --state: 1,2 (2 numbers; the 6 design states are x_m, y_m, psi_rad)",
        "none of the inputs",
    ] {
        assert!(
            debug_forms(fine).is_empty(),
            "{fine:?}: {:?}",
            debug_forms(fine)
        );
    }
}

fn temp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("agvlab-messages-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// Runs `agvlab args` in the checkout; its exit code and what it printed.
fn agvlab(args: &[&str]) -> (Option<i32>, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_agvlab"))
        .args(args)
        .current_dir(root())
        .env_remove("AGVLAB_INJECT_PANIC_AT_S")
        .output()
        .expect("runs");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stderr),
        String::from_utf8_lossy(&out.stdout)
    );
    (out.status.code(), text)
}

/// What is wrong with how `agvlab args` fails: it must fail, say `says`, and show no
/// `Debug` form.
fn problems(args: &[&str], says: &str) -> Vec<String> {
    let (code, text) = agvlab(args);
    let shown = args.join(" ");
    let mut found = Vec::new();
    if code.is_none_or(|c| c == 0) {
        found.push(format!(
            "agvlab {shown}: exit code {code:?}, expected a failure:\n{text}"
        ));
    }
    if !text.contains(says) {
        found.push(format!(
            "agvlab {shown}: the message does not say {says:?}:\n{text}"
        ));
    }
    let forms = debug_forms(&text);
    if !forms.is_empty() {
        found.push(format!(
            "agvlab {shown}: Rust's Debug form in what the user reads ({forms:?}):\n{text}"
        ));
    }
    found
}

/// Fails the test with every problem found.
fn assert_none(problems: &[String]) {
    assert!(
        problems.is_empty(),
        "{} problem(s):\n\n{}",
        problems.len(),
        problems.join("\n\n")
    );
}

fn bad(file: &str) -> String {
    format!("tests/data/bad/{file}")
}

/// Every subcommand with bad arguments or inputs, and what its message must say. `OUT`
/// stands for an output folder, `WORLDS` for a folder holding one bad world.
const CASES: &[(&str, &str)] = &[
    ("run no-such-world.toml", "no-such-world.toml"),
    (
        "run car_path_1 --vehicle no-such-vehicle",
        "no-such-vehicle",
    ),
    ("run car_path_1 --controller bogus", "unknown controller"),
    ("run car_path_1 --estimator bogus", "unknown estimator"),
    ("run car_path_1 --seed=-1", "--seed"),
    (
        "run --resolved no-such.resolved.toml",
        "no-such.resolved.toml",
    ),
    (
        "compare no-such-world.toml --controllers hinf",
        "no-such-world.toml",
    ),
    (
        "compare disturbance_profile_1 --controllers hinf,lqr --out OUT",
        "compare runs path worlds",
    ),
    ("compare --runs no-such-run-dir", "no-such-run-dir"),
    (
        "reproduce 8.1 --worlds no-such-worlds --out OUT",
        "no-such-worlds",
    ),
    ("reproduce 8.9", "8.9"),
    ("sweep no-such-sweep.toml", "no-such-sweep.toml"),
    (
        "sweep tests/data/bad/no_axes.sweep.toml --out OUT",
        "no_axes.sweep.toml",
    ),
    ("sweep smoke --shard 5/4", "5/4: a shard is i/N"),
    ("sweep smoke --shard x", "--shard"),
    ("sweep merge no-such-dir --out OUT", "no-such-dir"),
    (
        "linearize car --state 1,2 --input 0,0",
        "1,2 is 2 numbers for the 6 design states x_m, y_m,",
    ),
    (
        "linearize car --state 0,0,15,0,0,0 --input nan,0",
        "NaN,0 is 2 numbers for the 2 inputs torque_nm, steer_rad",
    ),
    (
        "linearize car --state 0,0,15,0,0,0 --input 0,0 --rho=-1",
        "--rho",
    ),
    (
        "linearize no-such-vehicle --state 0 --input 0",
        "no-such-vehicle",
    ),
    // A world where a vehicle belongs.
    (
        "linearize worlds/car_path_1.toml --state 0 --input 0",
        "car_path_1.toml",
    ),
    ("margins no-such-vehicle", "no-such-vehicle"),
    (
        "margins truck_trailer",
        "margins are for the car and the 4WS vehicle",
    ),
    (
        "feasibility --speeds=-5",
        "every speed must be a finite number > 0",
    ),
    ("feasibility --vehicle bogus", "bogus"),
    ("validate-plant no-such-vehicle", "no-such-vehicle"),
    (
        "validate-plant tests/data/bad/negative_mass.vehicle.toml",
        "negative_mass.vehicle.toml",
    ),
    (
        "convergence --worlds WORLDS --only negative_rate --no-validate --out OUT",
        "rates.control_hz",
    ),
    ("rollover no-such-vehicle", "no-such-vehicle"),
    (
        "rollover truck_trailer --out OUT",
        "the rollover manoeuvres steer a car",
    ),
    ("tire-curves no-such-vehicle --out OUT", "no-such-vehicle"),
    ("plot no-such-run-dir", "no-such-run-dir"),
    ("fmu no-such-vehicle", "no-such-vehicle"),
    ("fmu car --world no-such-world.toml", "no-such-world.toml"),
    ("fmu car --fmi 3", "--fmi"),
    ("ros2 no-such-world.toml", "no-such-world.toml"),
    ("ros2 car_path_1 --origin 100,0,0", "LAT,LON,ALT"),
    ("ros2 car_path_1 --realtime=-1", "a positive factor"),
    ("list --bogus", "--bogus"),
];

#[test]
fn every_command_fails_in_sentences() {
    let tmp = temp("commands");
    let out = tmp.join("out");
    let out = out.to_str().expect("utf-8");
    // A worlds folder with one bad world (`convergence` takes a folder).
    let worlds = tmp.join("worlds");
    std::fs::create_dir_all(&worlds).expect("worlds");
    std::fs::copy(
        root().join(bad("negative_rate.world.toml")),
        worlds.join("negative_rate.toml"),
    )
    .expect("copy");
    let worlds = worlds.to_str().expect("utf-8");
    let mut found = Vec::new();
    for (command, says) in CASES {
        let args: Vec<&str> = command
            .split_whitespace()
            .map(|a| match a {
                "OUT" => out,
                "WORLDS" => worlds,
                a => a,
            })
            .collect();
        found.extend(problems(&args, says));
    }
    // Every bad world, vehicle and sweep file of the corpus, through `run` and `sweep`.
    let mut files: Vec<PathBuf> = std::fs::read_dir(root().join("tests/data/bad"))
        .expect("corpus")
        .filter_map(Result::ok)
        .map(|e| e.path())
        .collect();
    files.sort();
    for f in &files {
        let name = f.file_name().and_then(|n| n.to_str()).unwrap_or_default();
        let path = bad(name);
        if name.ends_with(".vehicle.toml") {
            found.extend(problems(
                &["run", "car_path_1", "--vehicle", &path, "--out", out],
                name,
            ));
        } else if name.ends_with(".world.toml") {
            found.extend(problems(&["run", &path, "--out", out], name));
        } else if name.ends_with(".sweep.toml") {
            found.extend(problems(&["sweep", &path, "--out", out], name));
        }
    }
    let _ = std::fs::remove_dir_all(&tmp);
    assert_none(&found);
}

#[test]
fn list_prints_the_corpus_errors_in_sentences() {
    let (code, text) = agvlab(&[
        "list",
        "--vehicles",
        "tests/data/bad",
        "--worlds",
        "tests/data/bad",
    ]);
    assert_eq!(code, Some(0), "{text}");
    assert!(text.matches("INVALID").count() >= 20, "{text}");
    let forms = debug_forms(&text);
    assert!(
        forms.is_empty(),
        "Rust's Debug form in `agvlab list` ({forms:?}):\n{text}"
    );
}

/// A sweep of two short cases on the model plant, in `dir`.
fn small_sweep(dir: &Path) -> PathBuf {
    let file = dir.join("small.sweep.toml");
    let body = format!(
        "[sweep]\nname = \"small\"\nseed = 1\nworlds = [\"{}\"]\n\
         controllers = [\"hinf\"]\nplant = \"model\"\nduration_s = 1.0\n\
         mode = \"one-at-a-time\"\n\n[[axis]]\nparameter = \"actuator_lag_s\"\nvalues = [0.05]\n",
        root().join("worlds/car_path_3.toml").display()
    );
    std::fs::write(&file, body).expect("write");
    file
}

#[test]
fn a_sweep_directory_of_another_shard_is_refused_in_a_sentence() {
    let tmp = temp("shard");
    let file = small_sweep(&tmp);
    let file = file.to_str().expect("utf-8");
    let out = tmp.join("out");
    let out = out.to_str().expect("utf-8");
    let (code, text) = agvlab(&["sweep", file, "--shard", "0/4", "--out", out, "--jobs", "1"]);
    assert_eq!(code, Some(0), "{text}");
    let mut found = problems(
        &["sweep", file, "--out", out, "--jobs", "1"],
        "holds shard 0/4 of this sweep, not all cases; use another --out",
    );
    found.extend(problems(
        &["sweep", file, "--shard", "1/4", "--out", out, "--jobs", "1"],
        "holds shard 0/4 of this sweep, not shard 1/4; use another --out",
    ));
    let _ = std::fs::remove_dir_all(&tmp);
    assert_none(&found);
}
