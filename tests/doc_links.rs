//! Every relative link in the README and in `docs/` names a file that exists in the
//! repository (web links and in-page anchors are left alone).
use std::path::{Path, PathBuf};

/// The targets of the Markdown links `[text](target)` in `text`.
fn link_targets(text: &str) -> Vec<String> {
    let mut targets = Vec::new();
    let mut rest = text;
    while let Some(at) = rest.find("](") {
        rest = &rest[at + 2..];
        let Some(end) = rest.find(')') else { break };
        targets.push(rest[..end].to_string());
        rest = &rest[end..];
    }
    targets
}

fn markdown_files() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = vec![root.join("README.md")];
    let docs = std::fs::read_dir(root.join("docs")).expect("docs/ exists");
    files.extend(
        docs.map(|e| e.expect("a docs/ entry").path()).filter(|p| p.extension().is_some_and(|e| e == "md")),
    );
    files
}

#[test]
fn every_relative_link_in_the_readme_and_docs_resolves() {
    let mut broken = Vec::new();
    let mut checked = 0;
    for file in markdown_files() {
        let text = std::fs::read_to_string(&file).expect("readable Markdown");
        let dir = file.parent().expect("a folder");
        for target in link_targets(&text) {
            let path = target.split('#').next().unwrap_or("");
            if target.contains("://") || target.starts_with("mailto:") || path.is_empty() {
                continue;
            }
            checked += 1;
            if !dir.join(path).exists() {
                broken.push(format!("{}: {target}", file.display()));
            }
        }
    }
    assert!(checked > 20, "only {checked} links found: the parser is broken");
    assert!(broken.is_empty(), "links to files that do not exist:\n{}", broken.join("\n"));
}

#[test]
fn the_link_parser_finds_targets_and_skips_other_brackets() {
    let text = "see [a](docs/a.md) and [b](b.png#top), [not a link] (x), and ![c](c.png)";
    assert_eq!(link_targets(text), ["docs/a.md", "b.png#top", "c.png"]);
}
