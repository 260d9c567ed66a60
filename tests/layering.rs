//! The layers of the crate, checked by reading `src/` (no GPU): which module may
//! name which. `vk` knows no scene; `scene` knows no GPU; `render` (the
//! technique) and `reference` (the judge) both stand on `gpu_scene` and never
//! on each other, so the judge cannot inherit a bug of what it judges.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Top-level modules and the crate modules each may name. The commands (`lib`,
/// `main`, `bench`, `profile`, `view`) may name everything.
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
const COMMANDS: &[&str] = &["lib", "main", "bench", "profile", "view"];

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

/// Byte ranges of inline module blocks (`mod tests { ... }`) in `code`.
fn inline_modules(code: &str) -> Vec<std::ops::Range<usize>> {
    let mut ranges = Vec::new();
    let mut from = 0;
    while let Some(at) = code[from..].find("mod ") {
        let start = from + at;
        from = start + 4;
        if start > 0
            && code[..start]
                .chars()
                .last()
                .is_some_and(|c| c.is_alphanumeric() || c == '_')
        {
            continue;
        }
        let rest = code[from..].trim_start();
        let name = first_ident(rest);
        let after = rest[name.len()..].trim_start();
        if !name.is_empty() && after.starts_with('{') {
            let open = code.len() - after.len() + 1;
            ranges.push(open..open + matching_brace(&code[open..]));
        }
    }
    ranges
}

/// Every crate module named in `code`: `crate::m`, `crate::{m, n::x}`, and
/// `super::...::m` where that many `super`s reach the crate root from where
/// they stand: a file `depth` modules down (src/x.rs and src/x/mod.rs: 1,
/// src/x/y.rs: 2) plus the inline modules around them. A glob of the root
/// (`crate::*`) names everything: it is reported as "*".
fn named_modules(code: &str, depth: usize) -> BTreeSet<String> {
    let inline = inline_modules(code);
    let mut found = BTreeSet::new();
    let mut take = |rest: &str| {
        if rest.starts_with('*') {
            found.insert("*".to_string());
        } else if let Some(group) = rest.strip_prefix('{') {
            let end = matching_brace(group);
            for item in split_top_level(&group[..end]) {
                found.insert(first_ident(item.trim()));
            }
        } else {
            found.insert(first_ident(rest));
        }
    };
    let mut i = 0;
    while i < code.len() {
        let before = code[..i].chars().last();
        let word_start = !before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':');
        if word_start && code[i..].starts_with("crate::") {
            take(&code[i + 7..]);
            i += 7;
        } else if word_start && code[i..].starts_with("super::") {
            let mut k = 0;
            let mut j = i;
            while code[j..].starts_with("super::") {
                k += 1;
                j += 7;
            }
            let levels = depth + inline.iter().filter(|r| r.contains(&i)).count();
            if k == levels {
                take(&code[j..]);
            }
            i = j;
        } else {
            i += code[i..].chars().next().map_or(1, char::len_utf8);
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
fn top_level(files: &[(String, String, usize)]) -> BTreeSet<String> {
    files.iter().map(|f| f.0.clone()).collect()
}

/// (module, file) -> the crate modules it names that its rule does not allow.
/// Only names of top-level modules count (`super::bvh` inside an inline test
/// module is the module's own child; `crate::Error` is a root re-export).
fn violations(files: &[(String, String, usize)]) -> BTreeMap<String, Vec<String>> {
    let mut known = top_level(files);
    known.insert("*".to_string());
    let mut bad = BTreeMap::new();
    for (module, text, depth) in files {
        if COMMANDS.contains(&module.as_str()) {
            continue;
        }
        let allowed = RULES
            .iter()
            .find(|(m, _)| m == module)
            .map(|(_, a)| *a)
            .unwrap_or_else(|| panic!("module {module} has no layering rule: add it to RULES"));
        let wrong: Vec<String> = named_modules(&code_only(text), *depth)
            .into_iter()
            .filter(|m| known.contains(m) && m != module && !allowed.contains(&m.as_str()))
            .collect();
        if !wrong.is_empty() {
            bad.entry(module.clone()).or_insert_with(Vec::new).extend(wrong);
        }
    }
    bad
}

/// How many modules down from the crate root a file under src/ is.
fn module_depth(rel: &Path) -> usize {
    let parts: Vec<_> = rel.iter().map(|c| c.to_string_lossy().into_owned()).collect();
    let mod_rs = parts
        .last()
        .is_some_and(|p| p == "mod.rs" || p == "lib.rs" || p == "main.rs");
    parts.len() - usize::from(mod_rs && parts.len() > 1)
}

#[test]
fn every_module_names_only_the_layers_below_it() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut paths = Vec::new();
    rust_files(&src, &mut paths);
    let files: Vec<(String, String, usize)> = paths
        .iter()
        .map(|p| {
            let rel = p.strip_prefix(&src).unwrap();
            let module = rel
                .iter()
                .next()
                .unwrap()
                .to_string_lossy()
                .trim_end_matches(".rs")
                .to_string();
            (module, std::fs::read_to_string(p).unwrap(), module_depth(rel))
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
    let f = |m: &str, text: &str, depth: usize| (m.to_string(), text.to_string(), depth);
    let files = vec![
        f("reference", "use crate::render::plan::FramePlan;", 2),
        f("render", "use crate::{gpu_scene::bvh::Bvh, reference::bvh};", 1),
        f("vk", "fn x(s: crate::scene::Strategy) {}", 2),
        f("gpu_scene", "use super::render::Renderer;", 1),
        f("output", "use super::super::render::Frame;", 2),
        f("metrics", "use crate::*;", 1),
        // Allowed: prose, strings, a module's own children, what the rules permit.
        f(
            "scene",
            "// crate::vk is mentioned here\nlet s = \"crate::render\"; use crate::error::Result;",
            1,
        ),
        f(
            "render",
            "use crate::{gpu_scene::{bindings::*, view::GpuView}, vk::Device};",
            2,
        ),
        f("render", "use super::plan::FramePlan;", 2),
        f("error", "", 1),
        f("gpu_scene", "mod tests { use super::bvh::Bvh; }", 1),
        f("metrics", "mod tests { use super::*; }", 1),
        f("scene", "mod tests { use super::super::render::Frame; }", 1),
    ];
    let bad = violations(&files);
    assert_eq!(bad.get("reference"), Some(&vec!["render".to_string()]));
    assert_eq!(bad.get("render"), Some(&vec!["reference".to_string()]));
    assert_eq!(bad.get("vk"), Some(&vec!["scene".to_string()]));
    assert_eq!(bad.get("gpu_scene"), Some(&vec!["render".to_string()]));
    assert_eq!(bad.get("output"), Some(&vec!["render".to_string()]));
    assert_eq!(bad.get("metrics"), Some(&vec!["*".to_string()]));
    // Comments and strings are not dependencies; only the test module's arrow counts.
    assert_eq!(bad.get("scene"), Some(&vec!["render".to_string()]));
    assert_eq!(bad.len(), 7, "{bad:?}");
    // Where super:: reaches the root.
    assert_eq!(module_depth(Path::new("metrics.rs")), 1);
    assert_eq!(module_depth(Path::new("render/mod.rs")), 1);
    assert_eq!(module_depth(Path::new("render/plan.rs")), 2);
}

/// Whether `code` (comments and strings removed) holds the keyword `unsafe`.
fn has_unsafe(code: &str) -> bool {
    code.match_indices("unsafe").any(|(at, _)| {
        let before = code[..at].chars().last();
        let after = code[at + "unsafe".len()..].chars().next();
        let word = |c: Option<char>| c.is_some_and(|c| c.is_alphanumeric() || c == '_');
        !word(before) && !word(after)
    })
}

#[test]
fn unsafe_code_lives_in_src_vk_only() {
    // The raw Vulkan calls are the `vk` layer's: everything above it uses
    // its RAII wrappers (the viewer's semaphores once were raw).
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut paths = Vec::new();
    rust_files(&src, &mut paths);
    let outside: Vec<String> = paths
        .iter()
        .filter(|p| !p.starts_with(src.join("vk")))
        .filter(|p| has_unsafe(&code_only(&std::fs::read_to_string(p).unwrap())))
        .map(|p| p.strip_prefix(&src).unwrap().display().to_string())
        .collect();
    assert!(outside.is_empty(), "unsafe outside src/vk: {outside:?}");
    // The checker itself: a block counts, the word in a comment, a string
    // or a longer name does not.
    assert!(has_unsafe(&code_only("fn f() { unsafe { g() } }")));
    assert!(!has_unsafe(&code_only(
        "// unsafe\nlet s = \"unsafe\"; let not_unsafe_at_all = 1;"
    )));
}
