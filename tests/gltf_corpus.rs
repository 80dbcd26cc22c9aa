//! The glTF corpus (tests/gltf-corpus/): small files, each broken or odd in one way,
//! written by scripts/gltf-corpus.sh, which also ran the Khronos glTF-Validator on each
//! and recorded its verdict in verdicts.json beside them. Every file the validator finds
//! an error in must be refused in one line or loaded with a warning, the message naming
//! the defect (its keyword); none is accepted silently. Files it accepts must load,
//! unless the manifest says why not. A few go through the real binary too.
//!
//! Also replays tests/fuzz-regressions/gltf/: inputs the fuzzer (fuzz/, scripts/fuzz.sh)
//! once broke the loader with, in the fuzz target's layout.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use lightwave::scene::gltf::{load, load_from_memory, LoadOptions};
use serde_json::Value;

fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/gltf-corpus")
}

struct Case {
    file: String,
    defect: String,
    expect: String,
    keyword: String,
    why: Option<String>,
    side_files: Vec<String>,
    errors: u64,
    codes: String,
}

fn manifest() -> Vec<Case> {
    let text =
        std::fs::read_to_string(corpus().join("verdicts.json")).expect("tests/gltf-corpus/verdicts.json");
    let manifest: Value = serde_json::from_str(&text).expect("verdicts.json is JSON");
    let text_of = |v: &Value, key: &str| v[key].as_str().unwrap_or_default().to_owned();
    let files = manifest["files"].as_array().expect("a 'files' array");
    files
        .iter()
        .map(|f| Case {
            file: text_of(f, "file"),
            defect: text_of(f, "defect"),
            expect: text_of(f, "expect"),
            keyword: text_of(f, "keyword"),
            why: f["why"].as_str().map(str::to_owned),
            side_files: (f["side_files"].as_array().into_iter().flatten())
                .filter_map(|s| s.as_str().map(str::to_owned))
                .collect(),
            errors: f["validator"]["errors"].as_u64().expect("the validator's error count"),
            codes: f["validator"]["codes"]["errors"].to_string(),
        })
        .collect()
}

/// Whether `message` is one line that starts with `path`.
fn one_line(message: &str, path: &Path) -> bool {
    message.starts_with(&*path.to_string_lossy()) && !message.contains(['\n', '\r'])
}

#[test]
fn every_corpus_file_is_refused_warned_about_or_loaded_as_recorded() {
    let cases = manifest();
    assert!(cases.len() >= 60, "the corpus has only {} files", cases.len());
    let mut failures = Vec::new();
    let mut tally: HashMap<&str, usize> = HashMap::new();
    // LIGHTWAVE_CORPUS_VERBOSE=1 prints what the loader said about each file.
    let verbose = std::env::var_os("LIGHTWAVE_CORPUS_VERBOSE").is_some();
    for c in &cases {
        let path = corpus().join(&c.file);
        let fail = |why: String| format!("{} ({}; validator errors {}): {why}", c.file, c.defect, c.codes);
        // The manifest itself: an error the validator reports is refused or warned about,
        // and a refusal it does not share is explained.
        if c.errors > 0 && c.expect == "load" {
            failures.push(fail("the validator reports errors, so it must be refused or warned about".into()));
        }
        if c.errors == 0 && c.expect == "refuse" && c.why.is_none() {
            failures.push(fail("the validator accepts it: the manifest must say why it is refused".into()));
        }
        if c.expect != "load" && c.keyword.is_empty() {
            failures.push(fail("no keyword to look for".into()));
        }
        let result = load(&path, &LoadOptions::default());
        if verbose {
            match &result {
                Err(e) => eprintln!("{:<42} refused: {e}", c.file),
                Ok((_, r)) => eprintln!("{:<42} loaded: {:?}", c.file, r.warnings),
            }
        }
        match result {
            Err(e) => {
                *tally.entry("refused").or_default() += 1;
                if c.expect != "refuse" {
                    failures.push(fail(format!("refused, but it should {}: {e}", c.expect)));
                } else if !one_line(&e.message, &path) || !e.message.contains(&c.keyword) {
                    failures.push(fail(format!("the refusal should be one line with '{}': {e}", c.keyword)));
                }
            }
            Ok((_, report)) => {
                *tally.entry(if report.warnings.is_empty() { "silent" } else { "warned" }).or_default() += 1;
                if let Some(w) = report.warnings.iter().find(|w| !one_line(w, &path)) {
                    failures.push(fail(format!("a warning that is not one line naming the file: {w}")));
                }
                let named = report.warnings.iter().any(|w| w.contains(&c.keyword));
                match c.expect.as_str() {
                    "refuse" => failures
                        .push(fail(format!("loaded, but it should be refused: {:?}", report.warnings))),
                    "warn" if !named => failures.push(fail(format!(
                        "no warning says '{}' (silently accepted): {:?}",
                        c.keyword, report.warnings
                    ))),
                    _ => {}
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} corpus files:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
    // Every file in the folder is in the manifest (a stale one would go unchecked).
    let listed: Vec<&str> = cases
        .iter()
        .flat_map(|c| std::iter::once(c.file.as_str()).chain(c.side_files.iter().map(String::as_str)))
        .collect();
    for entry in std::fs::read_dir(corpus()).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().into_owned();
        assert!(name == "verdicts.json" || listed.contains(&name.as_str()), "{name} is not in verdicts.json");
    }
    eprintln!("corpus: {} files, {tally:?}", cases.len());
}

/// `render --validate` on a corpus file: (exit code, stderr).
fn render(file: &str) -> (Option<i32>, String) {
    let out = std::env::temp_dir().join(format!("lightwave-corpus-{}-{file}.png", std::process::id()));
    let output = Command::new(env!("CARGO_BIN_EXE_lightwave"))
        .args(["render", "--mode", "direct", "--width", "32", "--height", "18", "--validate", "--scene"])
        .arg(corpus().join(file))
        .arg("--out")
        .arg(&out)
        .output()
        .expect("run lightwave");
    let _ = std::fs::remove_file(&out);
    (output.status.code(), String::from_utf8_lossy(&output.stderr).into_owned())
}

#[test]
fn corpus_files_through_the_binary_are_refused_in_one_line_or_rendered_with_the_warning() {
    let cases = manifest();
    let case =
        |file: &str| cases.iter().find(|c| c.file == file).unwrap_or_else(|| panic!("{file} in the corpus"));
    for file in ["nodes-translation-1e30.gltf", "indices-out-of-range.gltf", "glb-bad-magic.glb"] {
        let c = case(file);
        assert_eq!(c.expect, "refuse");
        let (code, stderr) = render(file);
        assert!(!stderr.contains("panicked") && !stderr.contains("Validation Error"), "{file}: {stderr}");
        assert_eq!(code, Some(2), "{file}: {stderr}");
        let lines: Vec<&str> = stderr.lines().collect();
        assert_eq!(lines.len(), 1, "{file}: one line expected: {stderr}");
        assert!(lines[0].contains(file) && lines[0].contains(&c.keyword), "{file}: {}", lines[0]);
    }
    for file in ["cameras-yfov-zero.gltf", "meshes-no-primitives.gltf"] {
        let c = case(file);
        assert_eq!(c.expect, "warn");
        let (code, stderr) = render(file);
        assert!(!stderr.contains("panicked") && !stderr.contains("Validation Error"), "{file}: {stderr}");
        assert_eq!(code, Some(0), "{file}: {stderr}");
        assert!(stderr.lines().any(|l| l.contains(file) && l.contains(&c.keyword)), "{file}: {stderr}");
    }
}

// ---------------------------------------------------------------------------------------
// Fuzz regressions.

/// The fuzz target's input layout (fuzz/fuzz_targets/gltf_load.rs): the main file, then
/// side files, each after `SEPARATOR`, its name and a newline.
const SEPARATOR: &[u8] = b"\n--file:";

fn split_fuzz_input(data: &[u8]) -> (&[u8], HashMap<String, Vec<u8>>) {
    let mut parts = Vec::new();
    let mut rest = data;
    while let Some(i) = rest.windows(SEPARATOR.len()).position(|w| w == SEPARATOR) {
        parts.push(&rest[..i]);
        rest = &rest[i + SEPARATOR.len()..];
    }
    parts.push(rest);
    let mut files = HashMap::new();
    for part in &parts[1..] {
        let (name, bytes) = match part.iter().position(|&b| b == b'\n') {
            Some(i) => (&part[..i], &part[i + 1..]),
            None => (*part, &[][..]),
        };
        files.insert(String::from_utf8_lossy(name).into_owned(), bytes.to_vec());
    }
    (parts[0], files)
}

#[test]
fn fuzz_regressions_load_or_fail_in_one_line() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz-regressions/gltf");
    let mut inputs: Vec<PathBuf> = match std::fs::read_dir(&dir) {
        Ok(entries) => {
            entries.map(|e| e.unwrap().path()).filter(|p| p.extension().is_none_or(|e| e != "md")).collect()
        }
        Err(_) => Vec::new(),
    };
    inputs.sort();
    for input in &inputs {
        let data = std::fs::read(input).unwrap();
        let (main, files) = split_fuzz_input(&data);
        let name = "fuzz.gltf";
        let started = std::time::Instant::now();
        let result =
            std::panic::catch_unwind(|| load_from_memory(name, main, &files, &LoadOptions::default()));
        let shown = input.file_name().unwrap().to_string_lossy();
        match result {
            Err(_) => panic!("{shown}: the loader panicked"),
            Ok(Err(e)) => assert!(one_line(&e.message, Path::new(name)), "{shown}: {e}"),
            Ok(Ok((_, report))) => {
                assert!(
                    report.warnings.iter().all(|w| one_line(w, Path::new(name))),
                    "{shown}: {:?}",
                    report.warnings
                )
            }
        }
        // Some were hangs: each must now be quick, even unoptimised on a busy machine.
        assert!(started.elapsed().as_secs_f64() < 10.0, "{shown}: {:?}", started.elapsed());
    }
}
