//! The map a newcomer reads: every path ARCHITECTURE.md names exists in the tree.

/// The paths in `text` that start at a top-level folder of the repository (`crates/...`,
/// `src/...`, ...), without trailing punctuation; glob patterns (`*_cmds.rs`) left out.
fn named_paths(text: &str) -> Vec<String> {
    const ROOTS: [&str; 9] = [
        "crates/", "src/", "tests/", "benches/", "shaders/", "assets/", "web/", "scripts/",
        ".cargo/",
    ];
    let mut out = Vec::new();
    for word in text.split(|c: char| c.is_whitespace() || "`()[],;:".contains(c)) {
        let word = word.trim_end_matches(['.', ',', ')']);
        let starts = ROOTS.iter().any(|r| word.starts_with(r));
        let is_path = word
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "_./-".contains(c));
        if starts && is_path {
            out.push(word.to_string());
        }
    }
    out
}

#[test]
fn architecture_names_only_paths_that_exist() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("ARCHITECTURE.md")).unwrap();
    let paths = named_paths(&text);
    assert!(paths.len() > 20, "{paths:?}");
    let missing: Vec<&String> = paths.iter().filter(|p| !root.join(p).exists()).collect();
    assert!(
        missing.is_empty(),
        "ARCHITECTURE.md names paths that do not exist: {missing:?}"
    );
}

#[test]
fn a_named_path_is_found_and_a_glob_is_not() {
    let p = named_paths("see `crates/core/src/model/controller.rs`, and src/cli/*_cmds.rs.");
    assert_eq!(p, ["crates/core/src/model/controller.rs"]);
}
