//! Contract: the documentation is true to the code and self-contained.
//!
//! - The key tables of the book (`docs/src/`) are generated from the registry of
//!   documented keys and ranges (`agvlab::spec::params`) and the sweep parameters,
//!   not retyped: `AGVLAB_BLESS=1 cargo test --release --test it docs::` rewrites them
//!   in place.
//! - Every relative link of README.md and the book resolves, to a file and, where one
//!   is named, to a heading of it; `SUMMARY.md` lists every chapter.
//! - Nothing in the repository points outside it or at a tracker.
//! - The README's quick start runs: every CLI command of it, and its Rust snippet is
//!   `examples/quickstart.rs` (built with the tests).

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;

use agvlab::spec::params::{FileKind, markdown};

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
