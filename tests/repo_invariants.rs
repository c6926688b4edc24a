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

/// Words that tell the story of a text's writing in time: wrong the day after they are written.
const HISTORY_WORDS: &[&str] = &[
    "session",
    "yesterday",
    "today",
    "tomorrow",
    "last week",
    "recently",
    "for now",
    "used to",
    "until now",
    "as before",
    "previously",
    "this change",
];

/// The history words a line holds, as whole words, whatever their case.
fn history_words(line: &str) -> Vec<&'static str> {
    let l = line.to_lowercase();
    let word = |c: char| c.is_alphanumeric() || c == '_';
    HISTORY_WORDS
        .iter()
        .copied()
        .filter(|w| {
            l.match_indices(w).any(|(i, _)| {
                !l[..i].chars().next_back().is_some_and(word) && !l[i + w.len()..].chars().next().is_some_and(word)
            })
        })
        .collect()
}

/// Documentation and code describe the project, not the history of how it was written: no tracked
/// text outside the dated notebook (`docs/notebook/`) uses a history word ([`HISTORY_WORDS`]).
#[test]
fn no_tracked_file_tells_its_history() {
    let hits: Vec<String> = tracked_text()
        .into_iter()
        .filter(|(p, _)| p != Path::new("tests/repo_invariants.rs") && !p.starts_with("docs/notebook"))
        .flat_map(|(p, t)| {
            t.lines()
                .enumerate()
                .filter_map(|(i, l)| {
                    let w = history_words(l);
                    (!w.is_empty()).then(|| format!("{}:{} {w:?}", p.display(), i + 1))
                })
                .collect::<Vec<_>>()
        })
        .collect();
    assert!(hits.is_empty(), "history words in {hits:?}");
}

/// The history check finds its words as whole words in any case, and nothing else.
#[test]
fn the_history_check_finds_whole_words() {
    assert_eq!(history_words("Measured Today, as before."), ["today", "as before"]);
    assert!(history_words("sessions_total: a todayish name").is_empty());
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
                let ok = [beside, cited.clone()].iter().any(|c| files.contains(&normalised(c)));
                if !ok {
                    missing.push(format!("{}:{}: {word}", p.display(), i + 1));
                }
            }
        }
    }
    assert!(missing.is_empty(), "documents cited but not in the repository: {missing:?}");
}

/// GitHub's anchor of a Markdown heading: lower case, spaces to hyphens, punctuation dropped.
fn heading_anchor(heading: &str) -> String {
    heading
        .trim()
        .chars()
        .flat_map(char::to_lowercase)
        .filter_map(|c| match c {
            ' ' => Some('-'),
            '-' | '_' => Some(c),
            c if c.is_alphanumeric() => Some(c),
            _ => None,
        })
        .collect()
}

/// The anchors a Markdown file defines: its headings' and its `<a id="…"></a>` ones.
fn anchors_of(text: &str) -> BTreeSet<String> {
    let mut found: BTreeSet<String> = text
        .lines()
        .filter_map(|l| l.trim_start_matches('#').strip_prefix(' ').filter(|_| l.starts_with('#')))
        .map(heading_anchor)
        .collect();
    for part in text.split("<a id=\"").skip(1) {
        if let Some(id) = part.split('"').next() {
            found.insert(id.to_owned());
        }
    }
    found
}

/// Every `name.md#anchor` a tracked file cites (a link, or a code comment pointing into the
/// notebook) names an anchor that file defines, so that citations survive the documents' edits.
#[test]
fn every_cited_anchor_exists() {
    let texts: BTreeMap<PathBuf, String> = tracked_text().into_iter().collect();
    let mut broken = Vec::new();
    for (p, t) in &texts {
        if p == Path::new("tests/repo_invariants.rs") {
            continue;
        }
        for (i, line) in t.lines().enumerate() {
            for (at, _) in line.match_indices(".md#") {
                let start = line[..at]
                    .char_indices()
                    .rev()
                    .take_while(|(_, c)| c.is_alphanumeric() || "._/-".contains(*c))
                    .last()
                    .map_or(at, |(s, _)| s);
                let doc = &line[start..at + 3];
                let rest = &line[at + 4..];
                let anchor = rest.split(|c: char| c.is_whitespace() || ")]`,;:\"'".contains(c)).next().unwrap_or("");
                let anchor = anchor.trim_end_matches('.');
                let beside = p.parent().map_or(PathBuf::from(doc), |d| d.join(doc));
                let target =
                    [beside, PathBuf::from(doc)].into_iter().map(|c| normalised(&c)).find(|c| texts.contains_key(c));
                match target {
                    Some(c) if anchors_of(&texts[&c]).contains(anchor) => {}
                    _ => broken.push(format!("{}:{}: {doc}#{anchor}", p.display(), i + 1)),
                }
            }
        }
    }
    assert!(broken.is_empty(), "cited anchors that do not exist: {broken:?}");
}

/// The anchor check's slugs are GitHub's.
#[test]
fn heading_anchors_are_githubs() {
    assert_eq!(
        heading_anchor("`phong-lagarde`'s power, and what (tried, not kept)"),
        "phong-lagardes-power-and-what-tried-not-kept"
    );
    assert_eq!(heading_anchor("η from the horizon fit"), "η-from-the-horizon-fit");
    assert!(
        anchors_of("## The bake\n<a id=\"hand-off\"></a>\n")
            .is_superset(&["the-bake".to_owned(), "hand-off".to_owned()].into())
    );
}

/// `path` with `.` and `..` folded away, lexically.
fn normalised(path: &Path) -> PathBuf {
    path.components().fold(PathBuf::new(), |mut acc, comp| {
        match comp {
            std::path::Component::ParentDir => {
                acc.pop();
            }
            std::path::Component::CurDir => {}
            other => acc.push(other),
        }
        acc
    })
}

/// `unsafe` appears only in the audited places: glibc's trim threshold (one `mallopt` call) and the
/// bake's processor-specific code (the prefetch hint and the AVX-512 dispatch), one block each.
#[test]
fn unsafe_only_in_the_named_modules() {
    let expected: BTreeMap<&str, usize> = [
        ("crates/ambient-render/src/allocator.rs", 1),
        ("crates/ambient-bake/src/trace/prefetch.rs", 1),
        ("crates/ambient-bake/src/trace/avx2.rs", 4),
        ("crates/ambient-bake/src/trace/dispatch.rs", 2),
    ]
    .into();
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
    for c in ["crates/ambient-core", "crates/ambient-scene", "crates/ambient-bake"] {
        let d = deps(c);
        for gpu in ["wgpu", "winit", "egui", "egui-wgpu", "egui-winit", "ambient-render"] {
            assert!(!d.contains(gpu), "{c} depends on {gpu}");
        }
    }
    let core = deps("crates/ambient-core");
    assert!(!core.contains("ambient-bake") && !core.contains("gltf"), "ambient-core depends on the bake");
    // Scenes lie under the bake: the scene crate never sees the bake, the bake never parses glTF.
    let scene = deps("crates/ambient-scene");
    assert!(!scene.contains("ambient-bake") && !scene.contains("obvhs"), "ambient-scene depends on the bake");
    let bake = deps("crates/ambient-bake");
    assert!(bake.contains("ambient-scene") && !bake.contains("gltf"), "ambient-bake parses glTF itself");
    let render = deps("crates/ambient-render");
    for no in ["gltf", "ambient-bake", "ambient-scene"] {
        assert!(!render.contains(no), "ambient-render depends on {no}");
    }
    let libraries = ["crates/ambient-bake", "crates/ambient-scene", "crates/ambient-core"];
    for (p, t) in libraries.into_iter().flat_map(rust_files_under) {
        let code = code_of(&t);
        assert!(!code.contains("wgpu::") && !code.contains("use wgpu"), "{} uses wgpu", p.display());
    }
}

/// No `Result<_, String>` in the library crates: their errors are typed.
#[test]
fn library_errors_are_typed() {
    let mut hits = Vec::new();
    for dir in
        ["crates/ambient-core/src", "crates/ambient-scene/src", "crates/ambient-bake/src", "crates/ambient-render/src"]
    {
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

/// No module of a crate reaches, through its imports and paths, a module that reaches it back —
/// between submodules too: a child that uses its parent's items while the parent uses the child
/// is a cycle. A module is a file (`a/mod.rs` is `a`); its edges are its `crate::`, `super::` and
/// `self::` paths, resolved to the longest module they name, and the paths that start with one of
/// its own submodules. Test files (`tests.rs`) and `#[cfg(test)] mod tests` blocks are left out.
#[test]
fn no_module_cycles() {
    for krate in [
        "crates/ambient-core/src",
        "crates/ambient-scene/src",
        "crates/ambient-bake/src",
        "crates/ambient-render/src",
        "crates/ambient-app/src",
    ] {
        let graph = module_graph(krate);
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

/// The module graph of the crate under `krate` (see [`no_module_cycles`]): module path (`trace::bundle`;
/// the crate root is left out) → the modules it uses.
fn module_graph(krate: &str) -> BTreeMap<String, BTreeSet<String>> {
    let mut modules: BTreeMap<Vec<String>, String> = BTreeMap::new();
    for (p, t) in rust_files_under(krate) {
        let rel = p.strip_prefix(krate).expect("under the crate").with_extension("");
        let mut segs: Vec<String> = rel.components().map(|c| c.as_os_str().to_string_lossy().into_owned()).collect();
        if segs.last().is_some_and(|s| s == "mod") || segs == ["lib"] || segs == ["main"] {
            segs.pop();
        }
        if segs.is_empty() || segs.last().is_some_and(|s| s == "tests") {
            continue;
        }
        modules.insert(segs, code_of(t.split("#[cfg(test)]\nmod tests {").next().unwrap_or("")));
    }
    let known: BTreeSet<Vec<String>> = modules.keys().cloned().collect();
    let resolve = |path: &[String]| (1..=path.len()).rev().map(|k| path[..k].to_vec()).find(|p| known.contains(p));
    let ident = |s: &str| s.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect::<String>();
    let mut graph = BTreeMap::new();
    for (me, code) in &modules {
        let mut deps = BTreeSet::new();
        let bytes = code.as_bytes();
        for (i, _) in code.match_indices("::") {
            // The path that this `::` continues: its first segment and the segments after it.
            let start = code[..i].rfind(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':')).map_or(0, |s| s + 1);
            if start < i && bytes.get(start.wrapping_sub(1)) == Some(&b':') {
                continue;
            }
            let first = &code[start..i];
            if first.contains("::") || first.is_empty() {
                continue;
            }
            let mut rest: Vec<String> = Vec::new();
            let mut tail = &code[i..];
            while let Some(t) = tail.strip_prefix("::") {
                let seg = ident(t);
                if seg.is_empty() {
                    break;
                }
                tail = &t[seg.len()..];
                rest.push(seg);
            }
            let base: Vec<String> = match first {
                "crate" => Vec::new(),
                "self" => me.clone(),
                "super" => {
                    let ups = 1 + rest.iter().take_while(|s| *s == "super").count();
                    rest.drain(..ups - 1);
                    me[..me.len().saturating_sub(ups)].to_vec()
                }
                child => {
                    let mut c = me.clone();
                    c.push(child.to_owned());
                    if !known.contains(&c) {
                        continue;
                    }
                    me.clone()
                }
            };
            let mut full = base.clone();
            if !matches!(first, "crate" | "self" | "super") {
                full.push(first.to_owned());
            }
            full.extend(rest);
            let target = resolve(&full).unwrap_or(base);
            if &target != me && !target.is_empty() {
                deps.insert(target.join("::"));
            }
        }
        graph.insert(me.join("::"), deps);
    }
    graph
}

/// ARCHITECTURE.md's code map names every module: each crate's section (`### `crates/NAME``)
/// names each of its source files' modules in backticks (`` `bundle` ``, `` `gltf_load/` ``, or the
/// file's name), apart from the crate roots and `mod.rs` files (their folder stands for them).
#[test]
fn every_module_is_in_the_code_map() {
    let arch = std::fs::read_to_string(root().join("ARCHITECTURE.md")).expect("ARCHITECTURE.md");
    let mut missing = Vec::new();
    for krate in ["ambient-core", "ambient-scene", "ambient-bake", "ambient-render", "ambient-app"] {
        let heading = format!("### `crates/{krate}`");
        let section = arch.split(&heading).nth(1).unwrap_or_else(|| panic!("ARCHITECTURE.md: no {heading}"));
        let section = section.split("\n### ").next().unwrap_or("");
        let src = format!("crates/{krate}/src");
        for (p, _) in rust_files_under(&src) {
            let rel = p.strip_prefix(&src).expect("under the crate");
            let stem = rel.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
            if ["lib", "main"].contains(&stem.as_str()) && rel.parent() == Some(Path::new("")) {
                continue;
            }
            let name =
                if stem == "mod" { format!("{}/", rel.parent().expect("a folder").display()) } else { stem.clone() };
            let file = rel.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
            if !section.contains(&format!("`{name}`")) && !section.contains(&format!("`{file}`")) {
                missing.push(format!("{krate}: {}", rel.display()));
            }
        }
    }
    assert!(missing.is_empty(), "modules ARCHITECTURE.md's code map does not name: {missing:?}");
}

/// The cycle check sees a cycle between a module and its submodule, and resolves `super::` paths.
#[test]
fn the_module_graph_sees_submodules() {
    let g = module_graph("crates/ambient-bake/src");
    let uses = |a: &str, b: &str| g.get(a).is_some_and(|d| d.contains(b));
    assert!(uses("trace::bundle", "trace::rays"), "{:?}", g.get("trace::bundle"));
    assert!(uses("trace", "trace::build"), "{:?}", g.get("trace"));
    assert!(!uses("trace::rays", "trace"), "{:?}", g.get("trace::rays"));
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
        "crates/ambient-scene/src",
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
