//! The layers of the crate, checked by reading `src/` (no GPU): which module may
//! name which. `vk` knows no scene; `scene` knows no GPU; `render` (the
//! technique) and `reference` (the judge) both stand on `gpu_scene` and never
//! on each other, so the judge cannot inherit a bug of what it judges.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Top-level modules and the crate modules each may name. `lib`, `main` and
/// `bench` (the commands) may name everything.
const RULES: &[(&str, &[&str])] = &[
    ("error", &["scene"]),
    ("vk", &["error"]),
    ("scene", &["error"]),
    ("output", &["error", "scene"]),
    ("metrics", &["error"]),
    ("gpu_scene", &["error", "scene", "vk"]),
    ("render", &["error", "scene", "vk", "gpu_scene", "output"]),
    ("reference", &["error", "scene", "vk", "gpu_scene", "output"]),
];
const COMMANDS: &[&str] = &["lib", "main", "bench"];

/// The source without comments (line comments, doc comments, block comments)
/// and without string literals, so that prose never counts as a dependency.
fn code_only(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let b = text.as_bytes();
    let mut i = 0;
    while i < b.len() {
        if b[i..].starts_with(b"//") {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
        } else if b[i..].starts_with(b"/*") {
            let end = text[i + 2..].find("*/").map_or(b.len(), |e| i + 2 + e + 2);
            i = end;
        } else if b[i] == b'"' {
            i += 1;
            while i < b.len() && b[i] != b'"' {
                i += if b[i] == b'\\' { 2 } else { 1 };
            }
            i += 1;
            out.push_str("\"\"");
        } else {
            out.push(b[i] as char);
            i += 1;
        }
    }
    out
}

/// Every crate module named in `code`: `crate::m`, `crate::{m, n::x}`, and for
/// a file directly in `src/` (or a module's own mod.rs one level down) the
/// `super::m` that means the same.
fn named_modules(code: &str, super_is_crate: bool) -> BTreeSet<String> {
    let mut found = BTreeSet::new();
    let mut prefixes = vec!["crate::"];
    if super_is_crate {
        prefixes.push("super::");
    }
    for prefix in prefixes {
        let mut rest = code;
        while let Some(at) = rest.find(prefix) {
            let before = rest[..at].chars().last();
            rest = &rest[at + prefix.len()..];
            if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
                continue;
            }
            if let Some(group) = rest.strip_prefix('{') {
                let end = matching_brace(group);
                for item in split_top_level(&group[..end]) {
                    found.insert(first_ident(item.trim()));
                }
            } else {
                found.insert(first_ident(rest));
            }
        }
    }
    found.retain(|m| !m.is_empty() && m != "self" && m != "super");
    found
}

fn matching_brace(s: &str) -> usize {
    let mut depth = 0;
    for (i, c) in s.char_indices() {
        match c {
            '{' => depth += 1,
            '}' if depth == 0 => return i,
            '}' => depth -= 1,
            _ => {}
        }
    }
    s.len()
}

fn split_top_level(s: &str) -> Vec<&str> {
    let (mut parts, mut depth, mut start) = (Vec::new(), 0, 0);
    for (i, c) in s.char_indices() {
        match c {
            '{' => depth += 1,
            '}' => depth -= 1,
            ',' if depth == 0 => {
                parts.push(&s[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    parts.push(&s[start..]);
    parts
}

fn first_ident(s: &str) -> String {
    s.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect()
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let p = entry.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// The top-level modules of the crate.
fn top_level(files: &[(String, String, bool)]) -> BTreeSet<String> {
    files.iter().map(|f| f.0.clone()).collect()
}

/// (module, file) -> the crate modules it names that its rule does not allow.
/// Only names of top-level modules count (`super::bvh` inside an inline test
/// module is the module's own child; `crate::Error` is a root re-export).
fn violations(files: &[(String, String, bool)]) -> BTreeMap<String, Vec<String>> {
    let known = top_level(files);
    let mut bad = BTreeMap::new();
    for (module, text, super_is_crate) in files {
        if COMMANDS.contains(&module.as_str()) {
            continue;
        }
        let allowed = RULES
            .iter()
            .find(|(m, _)| m == module)
            .map(|(_, a)| *a)
            .unwrap_or_else(|| panic!("module {module} has no layering rule: add it to RULES"));
        let wrong: Vec<String> = named_modules(&code_only(text), *super_is_crate)
            .into_iter()
            .filter(|m| known.contains(m) && m != module && !allowed.contains(&m.as_str()))
            .collect();
        if !wrong.is_empty() {
            bad.entry(module.clone()).or_insert_with(Vec::new).extend(wrong);
        }
    }
    bad
}

#[test]
fn every_module_names_only_the_layers_below_it() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut paths = Vec::new();
    rust_files(&src, &mut paths);
    let files: Vec<(String, String, bool)> = paths
        .iter()
        .map(|p| {
            let rel = p.strip_prefix(&src).unwrap();
            let parts: Vec<_> = rel.iter().map(|c| c.to_string_lossy().into_owned()).collect();
            let module = parts[0].trim_end_matches(".rs").to_string();
            // `super::` reaches the crate root from src/x.rs and src/x/mod.rs.
            let super_is_crate = parts.len() == 1 || (parts.len() == 2 && parts[1] == "mod.rs");
            (module, std::fs::read_to_string(p).unwrap(), super_is_crate)
        })
        .collect();
    let modules: BTreeSet<&str> = files.iter().map(|f| f.0.as_str()).collect();
    for m in ["vk", "scene", "gpu_scene", "render", "reference"] {
        assert!(modules.contains(m), "src/{m} is missing: the test reads the wrong tree");
    }
    let bad = violations(&files);
    assert!(bad.is_empty(), "modules naming layers they must not: {bad:?}");
}

#[test]
fn the_checker_catches_each_kind_of_wrong_arrow() {
    let f = |m: &str, text: &str, sup: bool| (m.to_string(), text.to_string(), sup);
    let files = vec![
        f("reference", "use crate::render::plan::FramePlan;", false),
        f("render", "use crate::{gpu_scene::bvh::Bvh, reference::bvh};", false),
        f("vk", "fn x(s: crate::scene::Strategy) {}", false),
        f("gpu_scene", "use super::render::Renderer;", true),
        // Allowed: prose, strings, and what the rules permit.
        f(
            "scene",
            "// crate::vk is mentioned here\nlet s = \"crate::render\"; use crate::error::Result;",
            false,
        ),
        f(
            "render",
            "use crate::{gpu_scene::{bindings::*, view::GpuView}, vk::Device};",
            false,
        ),
        f("error", "", false),
        f("output", "", false),
        f("gpu_scene", "mod tests { use super::bvh::Bvh; }", true),
    ];
    let bad = violations(&files);
    assert_eq!(bad.get("reference"), Some(&vec!["render".to_string()]));
    assert_eq!(bad.get("render"), Some(&vec!["reference".to_string()]));
    assert_eq!(bad.get("vk"), Some(&vec!["scene".to_string()]));
    assert_eq!(bad.get("gpu_scene"), Some(&vec!["render".to_string()]));
    assert!(
        !bad.contains_key("scene"),
        "comments and strings are not dependencies: {bad:?}"
    );
    assert_eq!(bad.len(), 4, "{bad:?}");
}
