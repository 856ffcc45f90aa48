//! Checks on the source tree itself: the crates' layering, the `//!` line every file
//! starts with, file sizes, packages that build from their own files, and the paths that
//! docs/ARCHITECTURE.md names.

use std::path::{Path, PathBuf};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap()
}

/// The `.rs` files under `dir`, recursively, skipping build output.
fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            if path.file_name().is_some_and(|n| n != "target") {
                rust_files(&path, out);
            }
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

fn all_rust_files() -> Vec<PathBuf> {
    let mut files = Vec::new();
    for dir in ["crates", "tests", "xtask", "bench-harness", "python"] {
        rust_files(&root().join(dir), &mut files);
    }
    assert!(files.len() > 50, "found only {} files", files.len());
    files
}

/// The local crates each crate's `[dependencies]` names, by crate directory.
fn local_dependencies(manifest: &str, local: &[&str]) -> Vec<String> {
    let mut in_deps = false;
    let mut deps = Vec::new();
    for line in manifest.lines().map(str::trim) {
        if line.starts_with('[') {
            in_deps = line == "[dependencies]";
            continue;
        }
        if !in_deps {
            continue;
        }
        let name = line.split(['.', '=', ' ']).next().unwrap_or_default();
        if local.contains(&name) || name == "plotters" {
            deps.push(name.to_string());
        }
    }
    deps
}

/// Every crate depends only on crates of a lower layer: the two bottom crates on none of
/// ours, the collision modes, the rigid body and the fluid's walls on the contract below
/// them, `scene` on those, the studies and the pictures of runs on `scene`, the tool on
/// both.
#[test]
fn crates_depend_only_downwards() {
    let layers: [(&str, u32); 11] = [
        ("sdf-grid", 0),
        ("sph-core", 0),
        ("collide-core", 1),
        ("collide-penetration", 2),
        ("collide-predictive", 2),
        ("rigid", 2),
        ("fluid-walls", 3),
        ("scene", 4),
        ("harness", 5),
        ("render", 5),
        ("thinwall", 6),
    ];
    let names: Vec<&str> = layers.iter().map(|(n, _)| *n).collect();
    let layer = |n: &str| layers.iter().find(|(m, _)| *m == n).map(|(_, l)| *l);
    for (name, level) in layers {
        let manifest = std::fs::read_to_string(root().join("crates").join(name).join("Cargo.toml"))
            .unwrap_or_else(|e| panic!("crates/{name}/Cargo.toml: {e}"));
        for dep in local_dependencies(&manifest, &names) {
            if dep == "plotters" {
                assert_eq!(
                    name, "harness",
                    "only the studies draw plots; {name} depends on plotters"
                );
                continue;
            }
            let below = layer(&dep).unwrap();
            assert!(
                below < level,
                "{name} (layer {level}) depends on {dep} (layer {below})"
            );
        }
    }
    let walls = std::fs::read_to_string(root().join("crates/fluid-walls/Cargo.toml")).unwrap();
    let deps = local_dependencies(&walls, &names);
    assert!(
        deps.iter()
            .all(|d| ["sdf-grid", "sph-core", "collide-core", "rigid"].contains(&d.as_str())),
        "fluid-walls names no collision mode: {deps:?}"
    );
    // The Python package converts and calls the library crates and the pictures of runs:
    // it never reaches the studies or the command-line tool, whose work it would then
    // duplicate or hide.
    let python = std::fs::read_to_string(root().join("python/Cargo.toml")).unwrap();
    let deps = local_dependencies(&python, &names);
    assert!(
        deps.iter()
            .all(|d| ["sdf-grid", "sph-core", "collide-core", "scene", "render"].contains(&d.as_str())),
        "the Python package depends only on library crates and render: {deps:?}"
    );
    let rigid = std::fs::read_to_string(root().join("crates/rigid/Cargo.toml")).unwrap();
    let deps = local_dependencies(&rigid, &names);
    assert!(
        deps.iter()
            .all(|d| ["sdf-grid", "collide-core"].contains(&d.as_str())),
        "rigid knows no particles or fluids: {deps:?}"
    );
}

#[test]
fn every_file_says_what_it_is_for() {
    for file in all_rust_files() {
        let text = std::fs::read_to_string(&file).unwrap();
        assert!(
            text.starts_with("//!"),
            "{} does not start with a `//!` line",
            file.display()
        );
    }
}

/// No source file is longer than about 800 lines before its unit tests.
#[test]
fn source_files_stay_short() {
    for file in all_rust_files() {
        if file.starts_with(root().join("tests")) {
            continue;
        }
        let text = std::fs::read_to_string(&file).unwrap();
        let code = text
            .lines()
            .take_while(|l| !l.starts_with("#[cfg(test)]"))
            .count();
        assert!(code <= 800, "{}: {code} lines before its tests", file.display());
    }
}

/// A package builds from its own files: nothing it includes at compile time lies outside
/// its directory (`cargo package` would leave it out).
#[test]
fn packages_include_only_their_own_files() {
    for file in all_rust_files() {
        let text = std::fs::read_to_string(&file).unwrap();
        let package = file
            .ancestors()
            .find(|d| d.join("Cargo.toml").is_file())
            .unwrap()
            .to_path_buf();
        for (i, _) in text
            .match_indices("include_str!(\"")
            .chain(text.match_indices("include_bytes!(\""))
        {
            let rest = &text[i..];
            let start = rest.find('"').unwrap() + 1;
            let end = start + rest[start..].find('"').unwrap();
            let included = file.parent().unwrap().join(&rest[start..end]);
            let included = included.canonicalize().unwrap_or(included);
            assert!(
                included.starts_with(package.canonicalize().unwrap()),
                "{} includes {}, outside its package",
                file.display(),
                included.display()
            );
        }
    }
}

/// Every file or folder of the workspace that docs/ARCHITECTURE.md names in backquotes
/// exists.
#[test]
fn the_architecture_doc_names_real_paths() {
    let doc = std::fs::read_to_string(root().join("docs/ARCHITECTURE.md")).unwrap();
    let mut named = 0;
    for (i, quoted) in doc.split('`').enumerate() {
        let top = [
            "crates/",
            "docs/",
            "tests/",
            "xtask/",
            "bench-harness/",
            "scenes/",
            "results/",
            "python/",
            "examples/",
        ];
        let is_path = top.iter().any(|t| quoted.starts_with(t)) && !quoted.contains(' ');
        if i % 2 == 0 || !is_path {
            continue;
        }
        named += 1;
        assert!(
            root().join(quoted).exists(),
            "docs/ARCHITECTURE.md names `{quoted}`, which does not exist"
        );
    }
    assert!(named >= 5, "only {named} paths named");
}

/// Each crate's module files that docs/ARCHITECTURE.md names under the crate's heading
/// exist in that crate.
#[test]
fn the_architecture_doc_names_real_modules() {
    let doc = std::fs::read_to_string(root().join("docs/ARCHITECTURE.md")).unwrap();
    let mut checked = 0;
    for section in doc.split("\n### `").skip(1) {
        let dir = section.split('`').next().unwrap();
        let src = root().join(dir).join("src");
        if !src.is_dir() {
            continue;
        }
        // After the heading's closing backquote, odd pieces are inside backquotes.
        let body = section[dir.len() + 1..]
            .split("**Architecture invariant")
            .next()
            .unwrap();
        for (i, quoted) in body.split('`').enumerate() {
            let module = quoted.trim_end_matches('/');
            let is_module = quoted.ends_with(".rs") || (quoted.ends_with('/') && !quoted.contains(' '));
            if i % 2 == 0 || !is_module || quoted.contains("::") {
                continue;
            }
            checked += 1;
            assert!(
                src.join(module).exists(),
                "docs/ARCHITECTURE.md names `{quoted}` under {dir}, which has no {}",
                src.join(module).display()
            );
        }
    }
    assert!(checked >= 10, "only {checked} modules checked");
}
