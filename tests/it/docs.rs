//! Contract: the documentation is true to the code and self-contained.
//!
//! - The key tables of the book (`docs/src/`) are generated from the registry of
//!   documented keys and ranges (`agvlab::files::params`) and the sweep parameters,
//!   not retyped: `AGVLAB_BLESS=1 cargo test --release --test it docs::` rewrites them
//!   in place.
//! - Every count README.md, the book or a shipped file's description quotes that the
//!   code gives (the sweep parameters; a shipped sweep's cases, draws, worlds and
//!   controllers; the vehicles; the FMU's functions; the fuzzing's cases; an example's
//!   defaults) is the code's: `quotes` holds each as the page's words with `{}` for the
//!   count, and a table of sweeps or of a sweep's groups has the cases the sweep
//!   enumerates. `agvlab fmu`'s report on fmu.md is what the command prints.
//! - Measured figures (wall times, benches, memory) are written once, on
//!   `docs/src/performance.md`; the other pages link there, and the Monte-Carlo sweeps'
//!   wall times have one value each.
//! - Every relative link of README.md and the book resolves, to a file and, where one
//!   is named, to a heading of it; `SUMMARY.md` lists every chapter.
//! - No page cites a section of a design document the book does not have.
//! - Nothing in the repository points outside it or at a tracker.
//! - The README's quick start runs: every CLI command of it, and its Rust snippet is
//!   `examples/quickstart.rs` (built with the tests).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;

use agvlab::files::params::{FileKind, markdown};

use crate::common::root;

/// The book's chapters and the README.
fn pages() -> Vec<PathBuf> {
    let mut pages = vec![root().join("README.md")];
    let mut chapters: Vec<PathBuf> = std::fs::read_dir(root().join("docs/src"))
        .expect("docs/src")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    chapters.sort();
    pages.extend(chapters);
    pages
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn key_tables_are_generated_from_the_registry() {
    let sections = [
        ("vehicle keys", markdown(FileKind::Vehicle)),
        ("world keys", markdown(FileKind::World)),
        ("sweep keys", markdown(FileKind::Sweep)),
        (
            "sweep parameters",
            agvlab::sweep::spec::parameters_markdown(),
        ),
        ("fmu variables", fmu_variables()),
    ];
    let bless = std::env::var("AGVLAB_BLESS").is_ok_and(|v| v == "1");
    let mut stale = Vec::new();
    for (name, body) in &sections {
        let start = format!("<!-- generated: {name} -->\n");
        let end = format!("<!-- end: {name} -->");
        let holders: Vec<PathBuf> = pages()
            .into_iter()
            .filter(|p| read(p).contains(&start))
            .collect();
        assert_eq!(
            holders.len(),
            1,
            "{start:?} in {holders:?}: once in the docs"
        );
        let path = &holders[0];
        let mut text = read(path);
        assert_eq!(
            text.matches(&start).count(),
            1,
            "{}: {start:?} twice",
            path.display()
        );
        let (Some(a), Some(b)) = (text.find(&start), text.find(&end)) else {
            panic!("{} lacks {end:?}", path.display());
        };
        if text[a + start.len()..b] != **body {
            stale.push(format!("{}: {name}", path.display()));
            if bless {
                text.replace_range(a + start.len()..b, body);
                // Atomically: the other tests read the pages meanwhile.
                let tmp = path.with_extension("md.tmp");
                std::fs::write(&tmp, &text).expect("write the page");
                std::fs::rename(&tmp, path).expect("rename the page");
            }
        }
    }
    assert!(
        bless || stale.is_empty(),
        "tables out of date: {stale:?} (AGVLAB_BLESS=1 cargo test --release --test it docs::)"
    );
}

/// The FMU's variables of the three shipped vehicles, without a world.
fn fmu_variables() -> String {
    use agvlab::fmu::Definition;
    let def = |stem: &str| {
        Definition::new(&crate::common::vehicle(stem), None, stem).expect("definition")
    };
    let (car, ws4, truck) = (def("car"), def("ws4"), def("truck_trailer"));
    agvlab::fmu::description::variables_markdown(&[("car", &car), ("4WS", &ws4), ("truck", &truck)])
}

/// GitHub's and mdBook's anchor of a heading: lowercase, alphanumerics, `-` and `_`
/// kept, spaces to `-`, the rest dropped.
fn slug(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter_map(|c| match c {
            ' ' => Some('-'),
            c if c.is_alphanumeric() || c == '-' || c == '_' => Some(c),
            _ => None,
        })
        .collect()
}

/// The anchors of a Markdown page's headings (outside fenced code).
fn anchors(text: &str) -> BTreeSet<String> {
    let mut fenced = false;
    let mut out = BTreeSet::new();
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
        } else if !fenced && line.starts_with('#') {
            let heading = line.trim_start_matches('#');
            // Inline code keeps its text: `a_b` reads as a_b.
            out.insert(slug(&heading.replace('`', "")));
        }
    }
    out
}

/// The targets of `[text](target)` links outside fenced and inline code.
fn links(text: &str) -> Vec<String> {
    let mut fenced = false;
    let mut out = Vec::new();
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            continue;
        }
        if fenced {
            continue;
        }
        // Inline code spans are not links.
        let prose: String = line
            .split('`')
            .enumerate()
            .filter(|(i, _)| i % 2 == 0)
            .map(|(_, s)| s)
            .collect::<Vec<_>>()
            .join(" ");
        let mut rest = prose.as_str();
        while let Some(i) = rest.find("](") {
            let after = &rest[i + 2..];
            let Some(j) = after.find(')') else { break };
            out.push(after[..j].trim().to_owned());
            rest = &after[j..];
        }
    }
    out
}

#[test]
fn every_relative_link_resolves() {
    let mut broken = Vec::new();
    for page in pages() {
        let text = read(&page);
        for target in links(&text) {
            if target.starts_with("http://") || target.starts_with("https://") {
                continue;
            }
            let (file, anchor) = target.split_once('#').unwrap_or((&target, ""));
            let resolved = if file.is_empty() {
                page.clone()
            } else {
                page.parent().expect("a folder").join(file)
            };
            if !resolved.exists() {
                broken.push(format!("{}: {target} (no such file)", page.display()));
                continue;
            }
            if !anchor.is_empty()
                && resolved.extension().is_some_and(|e| e == "md")
                && !anchors(&read(&resolved)).contains(anchor)
            {
                broken.push(format!("{}: {target} (no such heading)", page.display()));
            }
        }
    }
    assert!(broken.is_empty(), "broken links:\n{}", broken.join("\n"));
}

#[test]
fn the_summary_lists_every_chapter() {
    let summary = read(&root().join("docs/src/SUMMARY.md"));
    let listed: BTreeSet<String> = links(&summary).into_iter().collect();
    for page in pages().iter().skip(1) {
        let name = page
            .file_name()
            .expect("name")
            .to_string_lossy()
            .into_owned();
        if name != "SUMMARY.md" {
            assert!(listed.contains(&name), "SUMMARY.md does not list {name}");
        }
    }
    for l in &listed {
        assert!(
            root().join("docs/src").join(l).exists(),
            "SUMMARY.md lists {l}: missing"
        );
    }
}

/// The repository's own text files (what `git ls-files` gives, or a walk without
/// `target/` and `out/` where git is absent).
fn repository_files() -> Vec<PathBuf> {
    let listed = Command::new("git")
        .args(["ls-files", "--cached", "--others", "--exclude-standard"])
        .current_dir(root())
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).into_owned());
    match listed {
        Some(list) => list.lines().map(|l| root().join(l)).collect(),
        None => {
            let mut out = Vec::new();
            let mut stack = vec![root().to_path_buf()];
            while let Some(dir) = stack.pop() {
                for e in std::fs::read_dir(&dir).into_iter().flatten().flatten() {
                    let p = e.path();
                    let name = e.file_name();
                    if p.is_dir() {
                        if !matches!(name.to_str(), Some("target" | "out" | ".git")) {
                            stack.push(p);
                        }
                    } else {
                        out.push(p);
                    }
                }
            }
            out
        }
    }
}

#[test]
fn nothing_points_outside_the_repository_or_at_a_tracker() {
    // The spellings, put together here so this file does not hold them: the path out of
    // the repository, the design file beside it, and the tracker's word (a tracker
    // users cannot see is named nowhere, with a number or without).
    let (outside, design) = (["..", "shared"].join("/"), ["DESIGN", "md"].join("."));
    let ticket = ["iss", "ue"].concat();
    let mut found = Vec::new();
    for path in repository_files() {
        let Ok(text) = std::fs::read_to_string(&path) else {
            continue; // binary files (figures)
        };
        for (n, line) in text.lines().enumerate() {
            let lower = line.to_lowercase();
            let tracker = lower.match_indices(&ticket).any(|(i, _)| {
                let before = lower[..i].chars().next_back();
                !before.is_some_and(char::is_alphanumeric)
            });
            if tracker || lower.contains(&outside) || line.contains(&design) {
                found.push(format!("{}:{}: {}", path.display(), n + 1, line.trim()));
            }
        }
    }
    assert!(
        found.is_empty(),
        "references outside the repository:\n{}",
        found.join("\n")
    );
}

#[test]
fn the_readme_is_a_front_door() {
    let readme = read(&root().join("README.md"));
    let lines = readme.lines().count();
    assert!(
        lines <= 200,
        "README.md has {lines} lines: the rest belongs in docs/"
    );
    // The two set-up commands, as CI and users run them.
    assert!(readme.contains("\ncargo run --release --locked -- reproduce all "));
    assert!(readme.contains("\nbash tests/run-all.sh "));
}

/// The README's fenced block after `marker`.
fn block_after<'a>(readme: &'a str, marker: &str) -> &'a str {
    let at = readme
        .find(marker)
        .unwrap_or_else(|| panic!("README.md lacks {marker}"));
    let rest = &readme[at..];
    let open = rest.find("```").expect("a fenced block");
    let body = &rest[open..];
    let body = &body[body.find('\n').expect("fence line") + 1..];
    &body[..body.find("```").expect("a closing fence")]
}

#[test]
fn the_quick_start_runs() {
    let readme = read(&root().join("README.md"));
    let cli = block_after(&readme, "<!-- quickstart: cli -->");
    let prefix = "cargo run --release --locked -- ";
    let commands: Vec<&str> = cli.lines().filter_map(|l| l.strip_prefix(prefix)).collect();
    assert!(
        commands.len() >= 3,
        "the CLI quick start has {} commands",
        commands.len()
    );
    let out = std::env::temp_dir().join(format!("agvlab-quickstart-{}", std::process::id()));
    for c in &commands {
        // Outputs go to a scratch folder, not the checkout's out/.
        let args: Vec<String> = c
            .split_whitespace()
            .map(|a| match a.strip_prefix("out/") {
                Some(rest) => out.join(rest).display().to_string(),
                None => a.to_owned(),
            })
            .collect();
        let o = Command::new(env!("CARGO_BIN_EXE_agvlab"))
            .args(&args)
            .current_dir(root())
            .output()
            .expect("run agvlab");
        assert!(
            o.status.success(),
            "agvlab {c}: {}\n{}",
            o.status,
            String::from_utf8_lossy(&o.stderr)
        );
    }
    let _ = std::fs::remove_dir_all(&out);
    // The Rust snippet is the example that cargo builds with the tests.
    let rust = block_after(&readme, "### Rust");
    let example = read(&root().join("examples/quickstart.rs"));
    assert!(
        example.contains(rust),
        "README.md's Rust quick start differs from examples/quickstart.rs"
    );
}

// ---- Counts: what the pages quote of the code ----------------------------------------

/// A page's text with every run of whitespace (line breaks included) as one space, so
/// a phrase matches however the page wraps it.
fn flat(text: &str) -> String {
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// The number words a page may write instead of digits.
const NUMBER_WORDS: [&str; 13] = [
    "zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten",
    "eleven", "twelve",
];

/// The number at the start of `s` as the page writes it, and its length in bytes: digits
/// (in groups of three after a space, a comma or a narrow space: `16 128`, `14,599`), or a
/// number word.
fn number_at(s: &str) -> Option<(String, usize)> {
    let bytes = s.as_bytes();
    if bytes.first().is_some_and(u8::is_ascii_digit) {
        let mut end = 0;
        while end < bytes.len() && bytes[end].is_ascii_digit() {
            end += 1;
        }
        // A group separator followed by exactly three digits continues the number.
        loop {
            let rest = &s[end..];
            let sep = [" ", ",", "\u{202f}", "\u{2009}"]
                .into_iter()
                .find(|sep| rest.starts_with(sep));
            let Some(sep) = sep else { break };
            let group = &rest.as_bytes()[sep.len()..];
            let three = group.len() >= 3 && group[..3].iter().all(u8::is_ascii_digit);
            if three && !group.get(3).is_some_and(u8::is_ascii_digit) {
                end += sep.len() + 3;
            } else {
                break;
            }
        }
        return Some((s[..end].to_owned(), end));
    }
    let word: String = s.chars().take_while(char::is_ascii_alphabetic).collect();
    (!word.is_empty()).then(|| (word.clone(), word.len()))
}

/// Whether the page's `written` number is `value`.
fn says(written: &str, value: u64) -> bool {
    let digits: String = written.chars().filter(char::is_ascii_digit).collect();
    if digits.is_empty() {
        usize::try_from(value)
            .ok()
            .and_then(|v| NUMBER_WORDS.get(v))
            .is_some_and(|w| written.eq_ignore_ascii_case(w))
    } else {
        digits == value.to_string()
    }
}

/// A count a file quotes: the words around it as the file has them, `{}` where each
/// count stands, and the counts the code gives, in order.
struct Quote {
    file: &'static str,
    words: &'static str,
    values: Vec<u64>,
}

fn quote(file: &'static str, words: &'static str, values: &[usize]) -> Quote {
    Quote {
        file,
        words,
        values: values.iter().map(|&v| v as u64).collect(),
    }
}

/// The problems of one quote: not found (the page was reworded: so must the check be), or
/// a count that is not the code's.
fn check_quote(q: &Quote) -> Vec<String> {
    let text = flat(&read(&root().join(q.file)));
    let words = flat(q.words);
    let pieces: Vec<&str> = words.split("{}").collect();
    assert_eq!(
        pieces.len(),
        q.values.len() + 1,
        "{:?}: one value per {{}}",
        q.words
    );
    assert!(!pieces[0].is_empty(), "{:?}: begin with words", q.words);
    let mut found = 0;
    let mut problems = Vec::new();
    for (at, _) in text.match_indices(pieces[0]) {
        let mut pos = at + pieces[0].len();
        let mut written = Vec::new();
        let whole = pieces[1..].iter().all(|piece| {
            let Some((number, len)) = number_at(&text[pos..]) else {
                return false;
            };
            written.push(number);
            pos += len;
            let follows = text[pos..].starts_with(piece);
            pos += piece.len();
            follows
        });
        if !whole {
            continue;
        }
        found += 1;
        if written.iter().zip(&q.values).any(|(w, &v)| !says(w, v)) {
            problems.push(format!(
                "{}: \"{}\" says {}; the code gives {}",
                q.file,
                q.words,
                written.join(", "),
                q.values
                    .iter()
                    .map(u64::to_string)
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
    }
    if found == 0 {
        problems.push(format!(
            "{}: no longer says \"{}\" (with numbers for {{}}): reword this check in \
             tests/it/docs.rs with the page",
            q.file, q.words
        ));
    }
    problems
}

/// The shipped sweeps, loaded and enumerated as `agvlab sweep` does, by file stem.
fn shipped_sweeps() -> BTreeMap<String, agvlab::sweep::Sweep> {
    let dir = root().join("worlds/sweeps");
    let mut out = BTreeMap::new();
    for e in std::fs::read_dir(&dir).expect("worlds/sweeps") {
        let p = e.expect("entry").path();
        if p.extension().is_some_and(|e| e == "toml") {
            let stem = p.file_stem().expect("stem").to_string_lossy().into_owned();
            let sweep =
                agvlab::sweep::Sweep::load(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            out.insert(stem, sweep);
        }
    }
    out
}

/// The shipped files of a folder with this extension, sorted.
fn shipped(dir: &str, ext: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(root().join(dir))
        .unwrap_or_else(|e| panic!("{dir}: {e}"))
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == ext))
        .collect();
    v.sort();
    v
}

/// The number that follows `key` in a source file (`--iterations`' default in a Python
/// example's argument parser, a bench's truncation).
fn number_after(file: &str, key: &str) -> f64 {
    let text = read(&root().join(file));
    let at = text
        .find(key)
        .unwrap_or_else(|| panic!("{file} has no {key}"))
        + key.len();
    let number: String = text[at..]
        .chars()
        .take_while(|c| c.is_ascii_digit() || *c == '.')
        .collect();
    number
        .parse()
        .unwrap_or_else(|_| panic!("{file}: {key}{number}"))
}

/// An integer `--NAME` default of a Python example's argument parser.
fn python_default(script: &str, name: &str) -> usize {
    number_after(script, &format!("\"--{name}\", type=int, default=")) as usize
}

/// Every count the README, the book and the shipped files' own descriptions quote that
/// the code gives, with the code's value (one line each: not formatted).
#[rustfmt::skip]
fn quotes() -> Vec<Quote> {
    let sweeps = shipped_sweeps();
    let sweep = |stem: &str| {
        sweeps
            .get(stem)
            .unwrap_or_else(|| panic!("no shipped sweep {stem}"))
    };
    let cases = |stem: &str| sweep(stem).cases.len();
    let worlds = |stem: &str| sweep(stem).world_files.len();
    let controllers = |stem: &str| sweep(stem).spec.sweep.controllers.len();
    let samples = |stem: &str| sweep(stem).spec.sweep.samples;
    let drawn = |stem: &str| sweep(stem).spec.random.len();
    let seconds = |stem: &str| {
        let d = sweep(stem).spec.sweep.duration_s.expect("a duration");
        assert!(d.fract() == 0.0, "{stem}: duration {d} s");
        d as usize
    };
    let kinds_of = |stem: &str| {
        let s = sweep(stem);
        s.worlds
            .iter()
            .map(|w| w.vehicle.vehicle.kind.as_str())
            .collect::<BTreeSet<_>>()
            .len()
    };
    let parameters = agvlab::sweep::parameter::TABLE.len();
    // The vehicles: the kinds of the shipped vehicle files.
    let vehicles = shipped("vehicles", "toml")
        .iter()
        .map(|p| {
            let v: toml::Value = toml::from_str(&read(p)).expect("a vehicle file");
            v["vehicle"]["kind"]
                .as_str()
                .expect("vehicle.kind")
                .to_owned()
        })
        .collect::<BTreeSet<_>>()
        .len();
    // The §8.5 disturbance profiles: disturbance_profile_N.toml.
    let profiles = shipped("worlds", "toml")
        .iter()
        .filter(|p| {
            let stem = p.file_stem().expect("stem").to_string_lossy();
            stem.strip_prefix("disturbance_profile_")
                .is_some_and(|n| n.chars().all(|c| c.is_ascii_digit()))
        })
        .count();
    // The FMU's C functions.
    let fmi2 = read(&root().join("fmu/src/lib.rs"))
        .matches("extern \"C\" fn fmi2")
        .count();
    let fuzz = crate::fuzz_files::case_count();
    let cem = "python/examples/train_cem.py";
    let (iterations, population, envs) = (
        python_default(cem, "iterations"),
        python_default(cem, "population"),
        python_default(cem, "envs"),
    );
    // `n_elite = max(2, round(elite × population))`.
    let elite = ((number_after(cem, "\"--elite\", type=float, default=") * population as f64)
        .round() as usize)
        .max(2);
    let held_out = {
        let text = read(&root().join(cem));
        let at = text.find("held_out = [").expect("held-out seeds");
        text[at..text[at..].find(']').expect("a list") + at]
            .split(',')
            .count()
    };
    // The sweep bench: the first cases of the smoke sweep, cut short.
    let bench = "benches/core.rs";
    let bench_cases = number_after(bench, "s.cases.truncate(") as usize;
    let bench_s = number_after(bench, "s.spec.sweep.duration_s = Some(") as usize;
    let (mc, mc_draws) = (cases("monte_carlo"), samples("monte_carlo"));
    vec![
        // The sweep parameters.
        quote("docs/src/sweeps.md", "The {} parameters, one row each of the table", &[parameters]),
        quote("docs/src/sweeps.md", "take any of the {} parameters listed above", &[parameters]),
        quote("docs/src/architecture.md", "`parameter` (the {} parameters, one table row each", &[parameters]),
        quote("docs/src/introduction.md", "seeded Monte-Carlo over {} parameters (design-model errors", &[parameters]),
        // The shipped sweeps' cases.
        quote("docs/src/sweeps.md", "`smoke` ({} cases, {} s runs): every controller on the {} vehicles", &[cases("smoke"), seconds("smoke"), kinds_of("smoke")]),
        quote("docs/src/sweeps.md", "`monte_carlo` ({} cases), and `monte_carlo_reduced`", &[mc]),
        quote("docs/src/sweeps.md", "### monte_carlo {} cases: {} draws of {} parameters per world", &[mc, mc_draws, drawn("monte_carlo")]),
        quote("docs/src/sweeps.md", "against the path controllers on the {} disturbance profiles", &[worlds("robustness_velocity")]),
        quote("docs/src/fidelity.md", "the same {} cases and the same {} random draws per world", &[cases("monte_carlo_reduced"), samples("monte_carlo_reduced")]),
        quote("docs/src/fidelity.md", "(all {} complete)", &[cases("monte_carlo_reduced")]),
        quote("README.md", "matches the {}-case Monte-Carlo's success rates", &[mc]),
        quote("README.md", "sweep worlds/sweeps/sensors.toml # {} cases:", &[cases("sensors")]),
        quote("docs/src/sensors-and-fusion.md", "`agvlab sweep worlds/sweeps/sensors.toml` ({} cases): the {} realistic worlds", &[cases("sensors"), worlds("sensors")]),
        quote("docs/src/sensors-and-fusion.md", "(`sensors_compensation`, {} cases; `sensors_gate`, {} cases;", &[cases("sensors_compensation"), cases("sensors_gate")]),
        quote("docs/src/roads.md", "`worlds/sweeps/roads.toml`: the {} road worlds × the {} path controllers", &[worlds("roads"), controllers("roads")]),
        quote("docs/src/roads.md", "which sets the speed in every curve), {} cases on the Rapier", &[cases("roads")]),
        quote("docs/src/roads.md", "Across the {} cases", &[cases("roads")]),
        quote("docs/src/highway-and-rollover.md", "`agvlab sweep worlds/sweeps/highway.toml` ({} cases)", &[cases("highway")]),
        quote("docs/src/performance.md", "| `monte_carlo` (the multibody; cases of {} s;", &[seconds("monte_carlo")]),
        quote("docs/src/performance.md", "`agvlab sweep roads` ({} cases", &[cases("roads")]),
        quote("docs/src/performance.md", "(91 of the {} cases broken", &[cases("robustness_mf")]),
        quote("docs/src/performance.md", "with its {} draws and with {} and {} ({}, {} and {} cases)", &[mc_draws, 4 * mc_draws, 16 * mc_draws, mc, 4 * mc, 16 * mc]),
        quote("worlds/sweeps/monte_carlo.toml", "description = \"{} cases: {} vehicles x {} controllers x {} random draws of {} parameters\"", &[mc, worlds("monte_carlo"), controllers("monte_carlo"), mc_draws, drawn("monte_carlo")]),
        quote("worlds/sweeps/monte_carlo_reduced.toml", "the monte_carlo sweep ({} cases)", &[cases("monte_carlo_reduced")]),
        // The vehicles and the disturbance profiles.
        quote("docs/src/architecture.md", "the path loops of the {} vehicles", &[vehicles]),
        quote("docs/src/design.md", "The chapter's controller for all {} vehicles", &[vehicles]),
        quote("docs/src/design.md", "one block for the {} vehicles", &[vehicles]),
        quote("docs/src/introduction.md", "The Rapier truth plant** of all {} vehicles", &[vehicles]),
        quote("docs/src/introduction.md", "and LQR on all {} vehicles", &[vehicles]),
        quote("docs/src/sensors-and-fusion.md", "down to 6 ticks per revolution, on all {} vehicles", &[vehicles]),
        quote("docs/src/sweeps.md", "case completes on all {} vehicles", &[vehicles]),
        quote("docs/src/introduction.md", "`[[events]]`, {} disturbance profiles", &[profiles]),
        quote("docs/src/flatness-and-dfkf.md", "the {} profiles ([Sweeps]", &[profiles]),
        // The FMU.
        quote("docs/src/fmu.md", "the {} `fmi2*` functions of FMI 2.0 co-simulation", &[fmi2]),
        quote("docs/src/architecture.md", "a `cdylib`: the {} `fmi2*` C functions", &[fmi2]),
        // The fuzzing of the shipped files.
        quote("docs/src/worlds-and-vehicles.md", "runs what loads for {} s on the design-model plant", &[crate::fuzz_files::RUN_S as usize]),
        quote("docs/src/worlds-and-vehicles.md", "a hang ({} s)", &[crate::fuzz_files::HANG_S as usize]),
        quote("docs/src/worlds-and-vehicles.md", "The shipped files give {} cases", &[fuzz]),
        // The training example's defaults.
        quote("docs/src/python-and-gymnasium.md", "each of {} iterations draws {} gain matrices, runs one episode of each on an {}-run vector environment", &[iterations, population, envs]),
        quote("docs/src/python-and-gymnasium.md", "refits the Gaussian to the best {}.", &[elite]),
        quote("docs/src/python-and-gymnasium.md", "on {} held-out seeds", &[held_out]),
        quote("docs/src/python-and-gymnasium.md", "| CEM, {} iterations, {} episodes |", &[iterations, iterations * population]),
        quote("docs/src/performance.md", "(`cargo bench --bench core -- sweep`: {} smoke cases of {} s)", &[bench_cases, bench_s]),
        quote("docs/src/performance.md", "The {}-case sweep bench above", &[bench_cases]),
        quote("docs/src/performance.md", "`python python/examples/train_cem.py` ({} iterations, {} episodes on an {}-run vector environment", &[iterations, iterations * population, envs]),
    ]
}

/// The Markdown tables of a page outside fenced code: the heading above each, its header
/// cells and its rows' cells.
fn tables(text: &str) -> Vec<(String, Vec<String>, Vec<Vec<String>>)> {
    let cells = |line: &str| -> Vec<String> {
        let inner = line.trim().trim_start_matches('|').trim_end_matches('|');
        inner.split('|').map(|c| c.trim().to_owned()).collect()
    };
    let mut out = Vec::new();
    let (mut fenced, mut heading) = (false, String::new());
    let mut current: Option<(String, Vec<String>, Vec<Vec<String>>)> = None;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
        }
        let row = !fenced && line.trim_start().starts_with('|');
        if !row {
            out.extend(current.take());
            if !fenced && line.starts_with('#') {
                heading = line.trim_start_matches('#').trim().to_owned();
            }
            continue;
        }
        match &mut current {
            None => current = Some((heading.clone(), cells(line), Vec::new())),
            Some((_, _, rows)) => {
                let separator = line.trim().chars().all(|c| "|-: ".contains(c));
                if !(rows.is_empty() && separator) {
                    rows.push(cells(line));
                }
            }
        }
    }
    out.extend(current);
    out
}

/// The name in backticks at the start of a cell (`` `smoke` (...) `` gives `smoke`).
fn code_name(cell: &str) -> Option<&str> {
    cell.strip_prefix('`')?.split('`').next()
}

#[test]
fn the_counts_the_pages_quote_are_the_codes() {
    let mut problems: Vec<String> = quotes().iter().flat_map(check_quote).collect();
    // Every table of shipped sweeps (first column `sweep`) and its `cases` column, and
    // every table of a sweep's groups (under the sweep's heading: controller, vehicle,
    // cases): the cases the sweep enumerates.
    let sweeps = shipped_sweeps();
    for page in pages() {
        for (heading, header, rows) in tables(&read(&page)) {
            let column = header.iter().position(|h| h == "cases");
            if header.first().is_some_and(|h| h == "sweep")
                && let Some(k) = column
            {
                for row in &rows {
                    let Some(sweep) = code_name(&row[0]).and_then(|n| sweeps.get(n)) else {
                        problems.push(format!(
                            "{}: row {:?}: no shipped sweep",
                            page.display(),
                            row[0]
                        ));
                        continue;
                    };
                    let n = sweep.cases.len() as u64;
                    if !row.get(k).is_some_and(|c| says(c, n)) {
                        problems.push(format!(
                            "{}: {} has {n} cases, not {:?}",
                            page.display(),
                            row[0],
                            row.get(k)
                        ));
                    }
                }
            }
            if let Some(sweep) = sweeps.get(&heading)
                && header.len() > 2
                && header[..3] == ["controller", "vehicle", "cases"]
            {
                for row in &rows {
                    let n = sweep
                        .cases
                        .iter()
                        .filter(|c| {
                            let kind = sweep.worlds[c.world].vehicle.vehicle.kind.as_str();
                            let name = c.controller.name();
                            let own = if name == "flatness" {
                                "dfkf"
                            } else {
                                "hinf-kf"
                            };
                            let label = if c.estimator.as_str() == own {
                                name
                            } else {
                                format!("{name} + {}", c.estimator.as_str())
                            };
                            label == row[0] && kind == row[1]
                        })
                        .count() as u64;
                    if n == 0 || !says(&row[2], n) {
                        problems.push(format!(
                            "{}: {heading}: {} on {} has {n} cases, not {}",
                            page.display(),
                            row[0],
                            row[1],
                            row[2]
                        ));
                    }
                }
            }
        }
    }
    assert!(
        problems.is_empty(),
        "counts out of date:\n{}",
        problems.join("\n")
    );
}

/// `agvlab fmu`'s report as fmu.md shows it: the command run again (with a stand-in for
/// the shared library, whose size is the build's) must print the same lines.
#[test]
fn the_fmu_transcript_is_the_commands() {
    let page = read(&root().join("docs/src/fmu.md"));
    let open = "```text\nwrote ";
    let start = page.find(open).expect("fmu.md shows `agvlab fmu`'s report") + "```text\n".len();
    let shown = &page[start..start + page[start..].find("```").expect("a closing fence")];
    let dir = std::env::temp_dir().join(format!("agvlab-docs-fmu-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a scratch folder");
    let library = dir.join("library.so");
    std::fs::write(&library, b"a stand-in").expect("the stand-in");
    let out = dir.join("car.fmu");
    let o = Command::new(env!("CARGO_BIN_EXE_agvlab"))
        .args(["fmu", "car", "--world", "car_path_3", "--out"])
        .arg(&out)
        .arg("--library")
        .arg(&library)
        .current_dir(root())
        .output()
        .expect("run agvlab fmu");
    let _ = std::fs::remove_dir_all(&dir);
    assert!(
        o.status.success(),
        "agvlab fmu: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let printed = String::from_utf8_lossy(&o.stdout).replace(&out.display().to_string(), "car.fmu");
    // The library's line is the build's; every other line is the code's.
    let keep = |text: &str| -> Vec<String> {
        text.lines()
            .filter(|l| !l.trim_start().starts_with("binaries/"))
            .map(str::to_owned)
            .collect()
    };
    assert_eq!(
        keep(shown),
        keep(&printed),
        "docs/src/fmu.md's `agvlab fmu` output is stale"
    );
}

// ---- Measured figures: written once, on the performance page --------------------------

/// The statements of a page: headings, table rows and code lines one by one, prose
/// sentences (a paragraph or a list item split at `. ` and `; `).
fn statements(text: &str) -> Vec<String> {
    fn flush(p: &mut String, out: &mut Vec<String>) {
        out.extend(p.split(". ").flat_map(|s| s.split("; ")).map(str::to_owned));
        p.clear();
    }
    let mut out = Vec::new();
    let mut paragraph = String::new();
    let mut fenced = false;
    for line in text.lines() {
        let t = line.trim();
        if t.starts_with("```") {
            fenced = !fenced;
            flush(&mut paragraph, &mut out);
        } else if fenced || t.starts_with('|') || t.starts_with('#') {
            flush(&mut paragraph, &mut out);
            out.push(line.to_owned());
        } else if t.is_empty() {
            flush(&mut paragraph, &mut out);
        } else {
            if t.starts_with("- ") {
                flush(&mut paragraph, &mut out);
            }
            paragraph.push_str(t);
            paragraph.push(' ');
        }
    }
    flush(&mut paragraph, &mut out);
    out
}

/// The measured times in seconds a statement gives: numbers with a decimal point before
/// ` s` (`138.4 s`; a world's or a case's whole seconds, `15 s`, and a stress, `0.2 s of
/// lag`, are durations, not measurements).
fn measured_seconds(statement: &str) -> Vec<String> {
    let mut out = Vec::new();
    for (at, _) in statement.match_indices(" s") {
        let after = &statement[at + 2..];
        if after.chars().next().is_some_and(char::is_alphanumeric) || after.starts_with(" of ") {
            continue;
        }
        let mut number: Vec<char> = statement[..at]
            .chars()
            .rev()
            .take_while(|c| c.is_ascii_digit() || *c == '.')
            .collect();
        number.reverse();
        let number: String = number.into_iter().collect();
        if number.contains('.') && number.starts_with(|c: char| c.is_ascii_digit()) {
            out.push(number);
        }
    }
    out
}

/// Whether `statement` names `name` as a word (`monte_carlo` is not in
/// `monte_carlo_reduced`).
fn names(statement: &str, name: &str) -> bool {
    // `highway` is not in `highway-and-rollover.md` either.
    let word = |c: char| c.is_ascii_alphanumeric() || c == '_' || c == '-';
    statement.match_indices(name).any(|(at, _)| {
        !statement[..at].chars().next_back().is_some_and(word)
            && !statement[at + name.len()..]
                .chars()
                .next()
                .is_some_and(word)
    })
}

/// What marks a measurement: a page other than the performance page that says one of
/// these is quoting a measured figure instead of linking to it.
const MEASUREMENT_MARKS: [&str; 7] = [
    "µs",
    "steps a second",
    "steps/s",
    "peak RSS",
    "whole-process runs",
    "2-core",
    "GNU `time`",
];

#[test]
fn measured_figures_are_written_once_on_the_performance_page() {
    let performance = root().join("docs/src/performance.md");
    let sweeps = shipped_sweeps();
    let mut problems = Vec::new();
    // The Monte-Carlo sweeps' wall times, under every name pages give them: one value
    // across the README and the book.
    let figures: [(&str, Vec<&str>); 2] = [
        (
            "the Monte-Carlo sweep's wall time",
            vec!["monte_carlo", "Monte-Carlo sweep", "Monte-Carlo's"],
        ),
        (
            "the reduced Monte-Carlo sweep's wall time",
            vec!["monte_carlo_reduced", "reduced sweep"],
        ),
    ];
    let mut values: Vec<BTreeSet<String>> = vec![BTreeSet::new(); figures.len()];
    for page in pages() {
        let text = read(&page);
        let here = page == performance;
        for (n, line) in text.lines().enumerate() {
            let marks: Vec<&str> = MEASUREMENT_MARKS
                .iter()
                .copied()
                .filter(|m| line.contains(m))
                .collect();
            let real_time = line
                .match_indices("× real time")
                .any(|(at, _)| line[..at].ends_with(|c: char| c.is_ascii_digit()));
            if !here && (!marks.is_empty() || real_time) {
                problems.push(format!(
                    "{}:{}: a measured figure ({}): write it on performance.md and link there",
                    page.display(),
                    n + 1,
                    if real_time {
                        "× real time".to_owned()
                    } else {
                        marks.join(", ")
                    }
                ));
            }
        }
        for statement in statements(&text) {
            let seconds = measured_seconds(&statement);
            if seconds.is_empty() {
                continue;
            }
            // A sweep's wall time is on the performance page only.
            let aliases = figures.iter().flat_map(|(_, n)| n.iter().copied());
            let mut named = sweeps.keys().map(String::as_str).chain(aliases);
            if !here && let Some(sweep) = named.find(|s| names(&statement, s)) {
                problems.push(format!(
                    "{}: {sweep}'s wall time ({}): write it on performance.md and link there",
                    page.display(),
                    seconds.join(", ")
                ));
            }
            for (i, (_, names_of)) in figures.iter().enumerate() {
                if names_of.iter().any(|n| names(&statement, n)) {
                    values[i].extend(seconds.iter().cloned());
                }
            }
        }
    }
    for ((what, _), seen) in figures.iter().zip(&values) {
        if seen.len() != 1 {
            problems.push(format!(
                "{what}: quoted as {seen:?}, one value on performance.md"
            ));
        }
    }
    assert!(
        problems.is_empty(),
        "measured figures:\n{}",
        problems.join("\n")
    );
}

#[test]
fn no_page_cites_a_design_document_the_book_lacks() {
    // The book's design page is docs/src/design.md, without numbered sections: a
    // "§" after the word names a document the book does not have. (The spelling is put
    // together so that this file does not hold it.)
    let citation = ["DESIGN", " §"].concat();
    let mut found = Vec::new();
    for path in repository_files() {
        let rel = path.strip_prefix(root()).unwrap_or(&path);
        let Ok(text) = std::fs::read_to_string(&path) else {
            continue;
        };
        for (n, line) in text.lines().enumerate() {
            if line.to_uppercase().contains(&citation) {
                found.push(format!("{}:{}: {}", rel.display(), n + 1, line.trim()));
            }
        }
    }
    assert!(
        found.is_empty(),
        "sections of a design document the book lacks:\n{}",
        found.join("\n")
    );
}
