//! The repository's structural invariants (ARCHITECTURE.md lists them, each with the test here that
//! enforces it). These read the tracked files as text; none needs a build of the code it checks.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").canonicalize().expect("repository root")
}

/// Every tracked file (`git ls-files`), relative to the root.
fn tracked() -> Vec<PathBuf> {
    let out = std::process::Command::new("git")
        .arg("ls-files")
        .arg("-z")
        .current_dir(root())
        .output()
        .expect("git ls-files (the tests run in a git checkout)");
    assert!(out.status.success(), "git ls-files failed");
    out.stdout
        .split(|&b| b == 0)
        .filter(|p| !p.is_empty())
        .map(|p| PathBuf::from(String::from_utf8_lossy(p).into_owned()))
        .collect()
}

/// Tracked text files: source, docs, scripts, configuration (generated data and images excluded).
fn tracked_text() -> Vec<(PathBuf, String)> {
    let text_ext = ["rs", "md", "wgsl", "py", "toml", "sh", "yml", "yaml", "json", "txt", "csv", ""];
    tracked()
        .into_iter()
        .filter(|p| {
            let ext = p.extension().and_then(|e| e.to_str()).unwrap_or("");
            text_ext.contains(&ext) && !p.starts_with("assets") && p.file_name().is_some_and(|n| n != "Cargo.lock")
        })
        .filter_map(|p| std::fs::read_to_string(root().join(&p)).ok().map(|t| (p, t)))
        .collect()
}

fn rust_files_under(dir: &str) -> Vec<(PathBuf, String)> {
    tracked_text().into_iter().filter(|(p, _)| p.starts_with(dir) && p.extension().is_some_and(|e| e == "rs")).collect()
}

/// Code without `//` comments (doc comments included), so that prose does not count as code.
fn code_of(text: &str) -> String {
    text.lines().map(|l| l.split("//").next().unwrap_or("")).collect::<Vec<_>>().join("\n")
}

#[test]
fn readme_is_at_most_300_lines() {
    let n = std::fs::read_to_string(root().join("README.md")).expect("README.md").lines().count();
    assert!(n <= 300, "README.md has {n} lines");
}

#[test]
fn no_rust_file_is_over_600_lines() {
    let long: Vec<String> = tracked_text()
        .into_iter()
        .filter(|(p, _)| p.extension().is_some_and(|e| e == "rs"))
        .filter(|(_, t)| t.lines().count() > 600)
        .map(|(p, t)| format!("{} ({} lines)", p.display(), t.lines().count()))
        .collect();
    assert!(long.is_empty(), "Rust files over 600 lines: {long:?}");
}

/// Documentation describes the project, not the history of how it was written: no tracked text
/// speaks of sessions (words that are wrong the day after they are written).
#[test]
fn no_tracked_file_tells_its_history() {
    let hits: Vec<String> = tracked_text()
        .into_iter()
        .filter(|(p, _)| p != Path::new("tests/repo_invariants.rs"))
        .flat_map(|(p, t)| {
            t.lines()
                .enumerate()
                .filter(|(_, l)| l.to_lowercase().contains("session"))
                .map(|(i, _)| format!("{}:{}", p.display(), i + 1))
                .collect::<Vec<_>>()
        })
        .collect();
    assert!(hits.is_empty(), "'session' in {hits:?}");
}

/// Every `.md` file a tracked file names exists in the repository (relative to the naming file, or
/// to the root).
#[test]
fn every_cited_document_exists() {
    let files: BTreeSet<PathBuf> = tracked().into_iter().collect();
    let mut missing = Vec::new();
    for (p, t) in tracked_text() {
        if p == Path::new("tests/repo_invariants.rs") {
            continue;
        }
        for (i, line) in t.lines().enumerate() {
            for word in line.split(|c: char| !(c.is_alphanumeric() || "._/-".contains(c))) {
                let Some(stem) = word.strip_suffix(".md") else { continue };
                if stem.is_empty() || stem.ends_with('/') {
                    continue;
                }
                let cited = PathBuf::from(word);
                let beside = p.parent().map_or(cited.clone(), |d| d.join(&cited));
                let ok = [beside, cited.clone()].iter().any(|c| {
                    let norm: PathBuf = c.components().fold(PathBuf::new(), |mut acc, comp| {
                        match comp {
                            std::path::Component::ParentDir => {
                                acc.pop();
                            }
                            std::path::Component::CurDir => {}
                            other => acc.push(other),
                        }
                        acc
                    });
                    files.contains(&norm)
                });
                if !ok {
                    missing.push(format!("{}:{}: {word}", p.display(), i + 1));
                }
            }
        }
    }
    assert!(missing.is_empty(), "documents cited but not in the repository: {missing:?}");
}

/// `unsafe` appears only in the audited places: glibc's trim threshold (one `mallopt` call) and the
/// bake's processor-specific code (the prefetch hint and the AVX-512 dispatch), one block each.
#[test]
fn unsafe_only_in_the_named_modules() {
    let expected: BTreeMap<&str, usize> =
        [("crates/ambient-render/src/allocator.rs", 1), ("crates/ambient-bake/src/trace/arch.rs", 7)].into();
    let mut found = BTreeMap::new();
    for (p, t) in tracked_text().into_iter().filter(|(p, _)| p.extension().is_some_and(|e| e == "rs")) {
        let code = code_of(&t);
        let n =
            code.matches("unsafe {").count() + code.matches("unsafe fn").count() + code.matches("unsafe impl").count();
        if n > 0 && p != Path::new("tests/repo_invariants.rs") {
            found.insert(p.display().to_string(), n);
        }
    }
    let found: BTreeMap<&str, usize> = found.iter().map(|(k, v)| (k.as_str(), *v)).collect();
    assert_eq!(found, expected);
}

/// The bake and the math never see the GPU or the window; the renderer never sees glTF.
#[test]
fn dependencies_point_one_way() {
    let manifest = |c: &str| std::fs::read_to_string(root().join(c).join("Cargo.toml")).expect("Cargo.toml");
    let deps = |c: &str| -> BTreeSet<String> {
        let m = manifest(c);
        let Some(section) = m.split("[dependencies]").nth(1) else { return BTreeSet::new() };
        let section = section.split("\n[").next().unwrap_or("");
        section
            .lines()
            .filter_map(|l| l.split(['=', '.']).next())
            .map(|s| s.trim().to_owned())
            .filter(|s| !s.is_empty())
            .collect()
    };
    for c in ["crates/ambient-core", "crates/ambient-bake"] {
        let d = deps(c);
        for gpu in ["wgpu", "winit", "egui", "egui-wgpu", "egui-winit", "ambient-render"] {
            assert!(!d.contains(gpu), "{c} depends on {gpu}");
        }
    }
    let core = deps("crates/ambient-core");
    assert!(!core.contains("ambient-bake") && !core.contains("gltf"), "ambient-core depends on the bake");
    let render = deps("crates/ambient-render");
    for no in ["gltf", "ambient-bake"] {
        assert!(!render.contains(no), "ambient-render depends on {no}");
    }
    for (p, t) in rust_files_under("crates/ambient-bake").into_iter().chain(rust_files_under("crates/ambient-core")) {
        let code = code_of(&t);
        assert!(!code.contains("wgpu::") && !code.contains("use wgpu"), "{} uses wgpu", p.display());
    }
}

/// No `Result<_, String>` in the library crates: their errors are typed.
#[test]
fn library_errors_are_typed() {
    let mut hits = Vec::new();
    for dir in ["crates/ambient-core/src", "crates/ambient-bake/src", "crates/ambient-render/src"] {
        for (p, t) in rust_files_under(dir) {
            let code = code_of(&t).replace(char::is_whitespace, "");
            let mut rest = code.as_str();
            while let Some(i) = rest.find("Result<") {
                rest = &rest[i + 7..];
                // The error type is what follows the last top-level comma before the closing '>'.
                let mut depth = 0i32;
                let mut last_comma = None;
                for (k, c) in rest.char_indices() {
                    match c {
                        '<' | '(' | '[' => depth += 1,
                        ')' | ']' => depth -= 1,
                        '>' if depth == 0 => {
                            if let Some(c) = last_comma
                                && &rest[c + 1..k] == "String"
                            {
                                hits.push(p.display().to_string());
                            }
                            break;
                        }
                        '>' => depth -= 1,
                        ',' if depth == 0 => last_comma = Some(k),
                        _ => {}
                    }
                }
            }
        }
    }
    assert!(hits.is_empty(), "Result<_, String> in {hits:?}");
}

/// No module of a crate depends on another that depends back on it. A module's dependencies are
/// the `crate::NAME` paths in its code — comments and the unit tests at the end of a file
/// (`#[cfg(test)]` onwards) excluded, since tests may look at anything — and submodules count as
/// their top-level module.
#[test]
fn no_module_cycles() {
    for krate in
        ["crates/ambient-core/src", "crates/ambient-bake/src", "crates/ambient-render/src", "crates/ambient-app/src"]
    {
        let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
        for (p, t) in rust_files_under(krate) {
            let rel = p.strip_prefix(krate).expect("under the crate");
            let top =
                rel.components().next().map(|c| c.as_os_str().to_string_lossy().trim_end_matches(".rs").to_owned());
            let Some(top) = top.filter(|t| t != "lib" && t != "main") else { continue };
            let code = code_of(t.split("#[cfg(test)]\nmod tests {").next().unwrap_or(""));
            let deps = graph.entry(top.clone()).or_default();
            let mut rest = code.as_str();
            while let Some(i) = rest.find("crate::") {
                rest = &rest[i + 7..];
                let name: String = rest.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
                if !name.is_empty() && name != top {
                    deps.insert(name);
                }
            }
        }
        // Depth-first search for a back edge.
        fn visit(
            n: &str,
            g: &BTreeMap<String, BTreeSet<String>>,
            path: &mut Vec<String>,
            done: &mut BTreeSet<String>,
        ) -> Option<Vec<String>> {
            if let Some(i) = path.iter().position(|p| p == n) {
                let mut cycle = path[i..].to_vec();
                cycle.push(n.to_owned());
                return Some(cycle);
            }
            if done.contains(n) {
                return None;
            }
            path.push(n.to_owned());
            for d in g.get(n).into_iter().flatten() {
                if let Some(c) = visit(d, g, path, done) {
                    return Some(c);
                }
            }
            path.pop();
            done.insert(n.to_owned());
            None
        }
        let mut done = BTreeSet::new();
        for n in graph.keys() {
            if let Some(cycle) = visit(n, &graph, &mut Vec::new(), &mut done) {
                panic!("{krate}: module cycle {}", cycle.join(" → "));
            }
        }
    }
}

/// Every test ARCHITECTURE.md names as an invariant's enforcer exists: `path::function` entries
/// point to a file that defines that function.
#[test]
fn architecture_names_real_tests() {
    let arch = std::fs::read_to_string(root().join("ARCHITECTURE.md")).expect("ARCHITECTURE.md");
    let mut checked = 0;
    for cell in arch.split('`') {
        let Some((file, func)) = cell.split_once("::") else { continue };
        if !(file.ends_with(".rs") && func.chars().all(|c| c.is_alphanumeric() || c == '_')) {
            continue;
        }
        let text = std::fs::read_to_string(root().join(file))
            .unwrap_or_else(|_| panic!("ARCHITECTURE.md names {file}, which does not exist"));
        assert!(
            text.contains(&format!("fn {func}(")),
            "ARCHITECTURE.md names {file}::{func}, which is not defined there"
        );
        checked += 1;
    }
    assert!(checked >= 6, "ARCHITECTURE.md names only {checked} tests");
}

/// Every GPU struct (`#[repr(C)]` in ambient-render) is compared with its WGSL twin in a naga
/// layout test in `shaders.rs` or next to it.
#[test]
fn every_gpu_struct_has_a_layout_test() {
    let shaders = std::fs::read_to_string(root().join("crates/ambient-render/src/shaders.rs")).expect("shaders.rs");
    for (p, t) in rust_files_under("crates/ambient-render/src") {
        let lines: Vec<&str> = t.lines().collect();
        for (i, l) in lines.iter().enumerate() {
            if !l.trim_start().starts_with("#[repr(C") {
                continue;
            }
            let Some(decl) = lines[i..].iter().find(|l| l.contains("struct ")) else { continue };
            let name: String = decl
                .split("struct ")
                .nth(1)
                .unwrap_or("")
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            assert!(shaders.contains(&format!("{name}::")), "{}: {name} has no layout test in shaders.rs", p.display());
        }
    }
}

/// Outputs go through `ambient_core::atomic`: no writer outside it creates files directly (a direct
/// `fs::write`, `File::create` or an image crate `save` would leave partial files on failure).
#[test]
fn writes_go_through_the_atomic_writer() {
    let mut direct = Vec::new();
    for dir in [
        "crates/ambient-core/src",
        "crates/ambient-bake/src",
        "crates/ambient-render/src",
        "crates/ambient-app/src",
        "xtask/src",
    ] {
        for (p, t) in rust_files_under(dir) {
            if p.ends_with("atomic.rs") {
                continue;
            }
            let code = code_of(t.split("#[cfg(test)]\nmod tests {").next().unwrap_or(""));
            for pattern in ["fs::write(", "File::create(", ".save(", "to_file(", "NamedTempFile"] {
                if code.contains(pattern) {
                    direct.push(format!("{}: {pattern}", p.display()));
                }
            }
        }
    }
    assert!(direct.is_empty(), "files written outside ambient_core::atomic: {direct:?}");
}
