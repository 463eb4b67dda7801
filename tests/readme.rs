//! Contract: the README's file tables are the registry of documented keys and ranges
//! (`agvlab::spec::params`) and the sweep parameters' ranges, generated, not retyped.
//! `AGVLAB_BLESS=1 cargo test --release --test readme` rewrites them in place.

use agvlab::spec::params::{FileKind, markdown};

fn section(name: &str, body: &str) -> (String, String, String) {
    (
        format!("<!-- generated: {name} -->\n"),
        body.to_owned(),
        format!("<!-- end: {name} -->"),
    )
}

#[test]
fn readme_file_tables_are_generated_from_the_registry() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md");
    let mut text = std::fs::read_to_string(&path).expect("README.md");
    let sections = [
        section("vehicle keys", &markdown(FileKind::Vehicle)),
        section("world keys", &markdown(FileKind::World)),
        section("sweep keys", &markdown(FileKind::Sweep)),
        section(
            "sweep parameters",
            &agvlab::sweep::spec::parameters_markdown(),
        ),
    ];
    let bless = std::env::var("AGVLAB_BLESS").is_ok_and(|v| v == "1");
    let mut stale = Vec::new();
    for (start, body, end) in &sections {
        let (Some(a), Some(b)) = (text.find(start.as_str()), text.find(end.as_str())) else {
            panic!("README.md lacks the markers {start:?} … {end:?}");
        };
        let current = &text[a + start.len()..b];
        if current != body {
            stale.push(start.trim().to_owned());
            if bless {
                text.replace_range(a + start.len()..b, body);
            }
        }
    }
    if bless {
        std::fs::write(&path, &text).expect("write README.md");
    } else {
        assert!(
            stale.is_empty(),
            "README.md tables out of date: {stale:?} (AGVLAB_BLESS=1 cargo test --release --test readme)"
        );
    }
}
