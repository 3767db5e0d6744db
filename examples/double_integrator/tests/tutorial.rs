//! The tutorial (`docs/your-own-system.md`) is this crate, character for
//! character: every code block the tutorial marks with
//! `<!-- file: PATH -->` is the whole file at PATH without its `//!` module
//! documentation and its `#[cfg(test)]` module (so a reader who types the
//! blocks in gets this crate, which the other tests build and run), and
//! every line of a `<!-- toml: PATH -->` block is a line of PATH. A test,
//! not a build: the tutorial cannot drift from the code it shows.

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The code of a source file as the tutorial shows it: the leading `//!`
/// lines and everything from `#[cfg(test)]` on left out, ends trimmed.
fn shown_part(source: &str) -> String {
    let body: Vec<&str> = source
        .lines()
        .skip_while(|line| line.starts_with("//!") || line.is_empty())
        .take_while(|line| !line.starts_with("#[cfg(test)]"))
        .collect();
    body.join("\n").trim().to_string()
}

/// `(marker kind, path, block text)` of every marked block: a
/// `<!-- KIND: PATH -->` line directly followed by a fenced block.
fn marked_blocks(tutorial: &str) -> Vec<(String, String, String)> {
    let lines: Vec<&str> = tutorial.lines().collect();
    let mut blocks = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        let Some(marker) = line
            .strip_prefix("<!-- ")
            .and_then(|rest| rest.strip_suffix(" -->"))
        else {
            continue;
        };
        let Some((kind, path)) = marker.split_once(": ") else {
            continue;
        };
        assert!(
            lines.get(i + 1).is_some_and(|l| l.starts_with("```")),
            "line {}: the marker {marker} is not followed by a code block",
            i + 1
        );
        let body: Vec<&str> = lines[i + 2..]
            .iter()
            .take_while(|l| !l.starts_with("```"))
            .copied()
            .collect();
        blocks.push((kind.to_string(), path.to_string(), body.join("\n")));
    }
    blocks
}

#[test]
fn every_file_the_tutorial_shows_is_the_crates_file() {
    let tutorial =
        std::fs::read_to_string(root().join("docs/your-own-system.md")).expect("the tutorial");
    let blocks = marked_blocks(&tutorial);
    let mut differ = Vec::new();
    for (kind, path, block) in &blocks {
        let file = std::fs::read_to_string(root().join(path)).expect(path);
        match kind.as_str() {
            "file" if shown_part(&file) != block.trim() => differ.push(format!(
                "{path}: the tutorial's block differs from the file (regenerate the block from the file)"
            )),
            "toml" => {
                for line in block.lines().filter(|l| !l.trim().is_empty()) {
                    if !file.lines().any(|f| f.trim() == line.trim()) {
                        differ.push(format!("{path}: the tutorial's line '{line}' is not in it"));
                    }
                }
            }
            "file" => {}
            other => differ.push(format!("unknown marker kind '{other}' for {path}")),
        }
    }
    assert!(differ.is_empty(), "{}", differ.join("\n"));
    // Every source file of the crate's library and binary is shown.
    let shown: Vec<&str> = blocks.iter().map(|(_, path, _)| path.as_str()).collect();
    for file in [
        "params.rs",
        "model.rs",
        "design.rs",
        "system.rs",
        "lib.rs",
        "main.rs",
    ] {
        let path = format!("examples/double_integrator/src/{file}");
        assert!(
            shown.contains(&path.as_str()),
            "the tutorial does not show {path}"
        );
    }
}

#[test]
fn a_changed_file_is_told_apart_from_its_block() {
    let tutorial = "<!-- file: x.rs -->\n```rust\nfn a() {}\n```\n";
    let blocks = marked_blocks(tutorial);
    assert_eq!(blocks.len(), 1);
    assert_eq!(shown_part("//! docs\n\nfn a() {}\n"), blocks[0].2);
    assert_ne!(shown_part("//! docs\n\nfn a() { }\n"), blocks[0].2);
    assert_eq!(
        shown_part("fn a() {}\n\n#[cfg(test)]\nmod tests {}\n"),
        blocks[0].2
    );
}
