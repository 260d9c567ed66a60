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
    ("metrics", &["error", "output"]),
    ("gpu_scene", &["error", "scene", "vk"]),
    ("render", &["error", "scene", "vk", "gpu_scene", "output"]),
    ("reference", &["error", "scene", "vk", "gpu_scene", "output"]),
    // `render --dump-probes`: reads a renderer's probes, writes files.
    ("probe_dump", &["error", "scene", "render", "output"]),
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
        } else if b[i] == b'\'' && b.get(i + 2) == Some(&b'\'') {
            // A character literal ('"' would otherwise open a string).
            out.push_str("' '");
            i += 3;
        } else if b[i..].starts_with(b"'\\") && b.get(i + 3) == Some(&b'\'') {
            out.push_str("' '");
            i += 4;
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

/// A module path from the crate root (`["render", "frame", "passes"]`).
type ModPath = Vec<String>;

/// One file under src/: its module path, its code (no comments or strings)
/// and its child modules declared `mod x;`.
struct SourceFile {
    rel: String,
    module: ModPath,
    code: String,
    children: BTreeSet<String>,
}

impl SourceFile {
    fn new(rel: &str, text: &str) -> SourceFile {
        let mut module: ModPath = rel.trim_end_matches(".rs").split('/').map(str::to_string).collect();
        if matches!(module.last().map(String::as_str), Some("mod" | "lib" | "main")) {
            module.pop();
        }
        let code = code_only(text);
        // `mod x;` anywhere (inline `mod x { .. }` blocks are not files).
        let children = code
            .match_indices("mod ")
            .filter(|(at, _)| !code[..*at].ends_with(|c: char| c.is_alphanumeric() || c == '_'))
            .filter_map(|(at, _)| {
                let rest = &code[at + 4..];
                let name = first_ident(rest);
                rest[name.len()..].trim_start().starts_with(';').then_some(name)
            })
            .filter(|n| !n.is_empty())
            .collect();
        SourceFile {
            rel: rel.to_string(),
            module,
            code,
            children,
        }
    }
}

/// The path that starts at byte `at` of `code` (idents joined by `::`,
/// ending in a `{group}` or `*`), every group expanded.
fn paths_at(code: &str, at: usize) -> Vec<ModPath> {
    let mut out = Vec::new();
    let mut prefix: ModPath = Vec::new();
    let mut rest = &code[at..];
    loop {
        let ident = first_ident(rest);
        if ident.is_empty() {
            if let Some(group) = rest.strip_prefix('{') {
                let end = matching_brace(group);
                for item in split_top_level(&group[..end]) {
                    let item = item.trim();
                    if item.is_empty() {
                        continue;
                    }
                    for tail in paths_at(item, 0) {
                        out.push(prefix.iter().cloned().chain(tail).collect());
                    }
                }
                return out;
            }
            break;
        }
        rest = &rest[ident.len()..];
        prefix.push(ident);
        match rest.strip_prefix("::") {
            Some(r) => rest = r,
            None => break,
        }
    }
    out.push(prefix);
    out
}

/// Every path `file` names, from the crate root: `crate::..`, `super::..`
/// (counted from where it stands, inline modules included), `self::..` and
/// paths that start with one of its own child modules.
fn named_paths(file: &SourceFile) -> Vec<ModPath> {
    let code = &file.code;
    let inline = inline_modules(code);
    let mut found = Vec::new();
    let mut i = 0;
    while i < code.len() {
        let before = code[..i].chars().last();
        let word_start = !before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':');
        let ident = if word_start {
            first_ident(&code[i..])
        } else {
            String::new()
        };
        if ident.is_empty() || !code[i + ident.len()..].starts_with("::") {
            i += code[i..].chars().next().map_or(1, char::len_utf8);
            continue;
        }
        let inner = inline.iter().filter(|r| r.contains(&i)).count();
        let (base, from): (ModPath, usize) = match ident.as_str() {
            "crate" => (Vec::new(), i + 7),
            "self" if inner == 0 => (file.module.clone(), i + 6),
            "super" => {
                let mut j = i;
                let mut k: usize = 0;
                while code[j..].starts_with("super::") {
                    k += 1;
                    j += 7;
                }
                let up = k.saturating_sub(inner);
                if k <= inner || up > file.module.len() {
                    i = j;
                    continue;
                }
                (file.module[..file.module.len() - up].to_vec(), j)
            }
            name if inner == 0 && file.children.contains(name) => (file.module.clone(), i),
            _ => {
                i += ident.len();
                continue;
            }
        };
        for tail in paths_at(code, from) {
            found.push(base.iter().cloned().chain(tail).collect());
        }
        i = from.max(i + ident.len());
    }
    found
}

/// Names each file re-exports (`pub use a::b::X;`): name -> the path it stands for.
fn reexports(file: &SourceFile) -> BTreeMap<String, ModPath> {
    let mut map = BTreeMap::new();
    let code = &file.code;
    let starts = code
        .match_indices("pub use ")
        .map(|(at, m)| at + m.len())
        .chain(code.match_indices("pub(crate) use ").map(|(at, m)| at + m.len()));
    for start in starts {
        let statement = &code[start..code[start..].find(';').map_or(code.len(), |e| start + e)];
        let probe = SourceFile {
            rel: file.rel.clone(),
            module: file.module.clone(),
            code: statement.to_string(),
            children: file.children.clone(),
        };
        for path in named_paths(&probe) {
            if let Some(last) = path.last().filter(|l| *l != "*") {
                map.insert(last.clone(), path);
            }
        }
    }
    map
}

/// The file that defines what `path` names: the deepest module file on the
/// path, followed through its re-exports.
fn defining_file(
    path: &[String],
    files: &[SourceFile],
    exports: &[BTreeMap<String, ModPath>],
    hops: usize,
) -> Option<usize> {
    let (depth, index) = (0..=path.len())
        .rev()
        .find_map(|n| files.iter().position(|f| f.module == path[..n]).map(|i| (n, i)))?;
    match (path.get(depth), hops) {
        (Some(name), 0..8) => match exports[index].get(name) {
            Some(target) if target.as_slice() != path => {
                let mut next = target.clone();
                next.extend(path[depth + 1..].iter().cloned());
                defining_file(&next, files, exports, hops + 1).or(Some(index))
            }
            _ => Some(index),
        },
        _ => Some(index),
    }
}

/// Paths that start with a module `file` imported by name (`use
/// crate::render::frame;` then `frame::passes::Pass`), from the crate root.
fn through_imported_modules(file: &SourceFile, named: &[ModPath], files: &[SourceFile]) -> Vec<ModPath> {
    let modules: BTreeMap<&String, &ModPath> = named
        .iter()
        .filter(|p| p.len() > file.module.len() || !p.starts_with(&file.module))
        .filter(|p| files.iter().any(|f| &f.module == *p))
        .filter_map(|p| Some((p.last()?, p)))
        .filter(|(name, _)| !file.children.contains(*name))
        .collect();
    let code = &file.code;
    let mut found = Vec::new();
    for (name, module) in modules {
        let pattern = format!("{name}::");
        for (at, _) in code.match_indices(&pattern) {
            let before = code[..at].chars().last();
            if before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':') {
                continue;
            }
            for tail in paths_at(code, at + pattern.len()) {
                found.push(module.iter().cloned().chain(tail).collect());
            }
        }
    }
    found
}

/// The import circles among `files`: every group of two or more files each
/// of which reaches the others through the paths they name (Tarjan's
/// strongly connected components), as sorted lists of their names.
fn import_circles(files: &[SourceFile]) -> Vec<Vec<String>> {
    let exports: Vec<_> = files.iter().map(reexports).collect();
    let edges: Vec<BTreeSet<usize>> = files
        .iter()
        .enumerate()
        .map(|(i, f)| {
            let mut paths = named_paths(f);
            paths.extend(through_imported_modules(f, &paths, files));
            paths
                .iter()
                .filter_map(|p| defining_file(p, files, &exports, 0))
                .filter(|&j| j != i)
                .collect()
        })
        .collect();
    struct Tarjan<'a> {
        edges: &'a [BTreeSet<usize>],
        index: Vec<Option<usize>>,
        low: Vec<usize>,
        stack: Vec<usize>,
        on_stack: Vec<bool>,
        next: usize,
        groups: Vec<Vec<usize>>,
    }
    impl Tarjan<'_> {
        fn visit(&mut self, v: usize) {
            self.index[v] = Some(self.next);
            self.low[v] = self.next;
            self.next += 1;
            self.stack.push(v);
            self.on_stack[v] = true;
            for &w in self.edges[v].iter() {
                match self.index[w] {
                    None => {
                        self.visit(w);
                        self.low[v] = self.low[v].min(self.low[w]);
                    }
                    Some(iw) if self.on_stack[w] => self.low[v] = self.low[v].min(iw),
                    Some(_) => {}
                }
            }
            if Some(self.low[v]) == self.index[v] {
                let mut group = Vec::new();
                while let Some(w) = self.stack.pop() {
                    self.on_stack[w] = false;
                    group.push(w);
                    if w == v {
                        break;
                    }
                }
                self.groups.push(group);
            }
        }
    }
    let n = files.len();
    let mut t = Tarjan {
        edges: &edges,
        index: vec![None; n],
        low: vec![0; n],
        stack: Vec::new(),
        on_stack: vec![false; n],
        next: 0,
        groups: Vec::new(),
    };
    for v in 0..n {
        if t.index[v].is_none() {
            t.visit(v);
        }
    }
    let mut circles: Vec<Vec<String>> = t
        .groups
        .into_iter()
        .filter(|g| g.len() > 1)
        .map(|g| {
            let mut names: Vec<String> = g.into_iter().map(|i| files[i].rel.clone()).collect();
            names.sort();
            names
        })
        .collect();
    circles.sort();
    circles
}

fn source_files() -> Vec<SourceFile> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut paths = Vec::new();
    rust_files(&src, &mut paths);
    paths.sort();
    paths
        .iter()
        .map(|p| {
            let rel = p.strip_prefix(&src).unwrap().to_string_lossy().replace('\\', "/");
            SourceFile::new(&rel, &std::fs::read_to_string(p).unwrap())
        })
        .collect()
}

#[test]
fn no_two_files_import_each_other_even_through_others() {
    let files = source_files();
    assert!(files.len() > 40, "read {} files: the wrong tree?", files.len());
    let circles = import_circles(&files);
    assert!(circles.is_empty(), "import circles among files: {circles:#?}");
}

/// Paths as their segments (`&["scene", "Strategy"]`).
type Paths = &'static [&'static [&'static str]];

/// Inside the technique: `plan` and `frame` are pure CPU (no Vulkan, no
/// GPU code); `gpu` records what the pass list says and knows no plan and
/// no scene, but for the one setting that decides how its render passes
/// are made (`scene::Strategy`: per-face, multiview or layered). Each row:
/// the directory, the paths its files must not name, the exceptions.
const INSIDE_RENDER: &[(&str, Paths, Paths)] = &[
    ("render/plan/", &[&["vk"], &["render", "gpu"]], &[]),
    ("render/frame/", &[&["vk"], &["render", "gpu"]], &[]),
    (
        "render/gpu/",
        &[&["render", "plan"], &["scene"]],
        &[&["scene", "Strategy"]],
    ),
];

/// The files breaking `INSIDE_RENDER`, with the path each names.
fn render_violations(files: &[SourceFile]) -> Vec<(String, String)> {
    let all = files;
    let mut bad = Vec::new();
    for f in files {
        let Some((_, banned, allowed)) = INSIDE_RENDER.iter().find(|(dir, ..)| f.rel.starts_with(dir)) else {
            continue;
        };
        let starts = |p: &[String], with: &[&str]| p.len() >= with.len() && p.iter().zip(with).all(|(a, b)| a == b);
        let mut paths = named_paths(f);
        paths.extend(through_imported_modules(f, &paths, all));
        for p in paths {
            if banned.iter().any(|b| starts(&p, b)) && !allowed.iter().any(|a| starts(&p, a)) {
                bad.push((f.rel.clone(), p.join("::")));
            }
        }
        // Raw Vulkan through the `ash` crate counts as the `vk` layer.
        let pure = banned.iter().any(|b| b == &["vk"]);
        if pure
            && f.code
                .match_indices("ash::")
                .any(|(at, _)| !f.code[..at].ends_with(|c: char| c.is_alphanumeric() || c == '_'))
        {
            bad.push((f.rel.clone(), "ash".into()));
        }
    }
    bad
}

#[test]
fn plan_and_frame_are_pure_and_gpu_knows_no_plan() {
    let files = source_files();
    for dir in ["render/plan/", "render/frame/", "render/gpu/"] {
        assert!(files.iter().any(|f| f.rel.starts_with(dir)), "no file in src/{dir}");
    }
    let bad = render_violations(&files);
    assert!(bad.is_empty(), "arrows against the layers inside render: {bad:#?}");
}

#[test]
fn the_file_checks_catch_circles_re_exports_and_wrong_arrows() {
    let f = SourceFile::new;
    // a -> b -> c -> a through crate::, super:: and a child module's path.
    let circle = vec![
        f("m/mod.rs", "mod a; mod b; pub use b::Thing;"),
        f("m/a.rs", "use crate::m::Thing;"),
        f("m/b.rs", "use super::c::helper;"),
        f("m/c.rs", "fn f() { super::a::g() }"),
        f("lone.rs", "use crate::m::{a::g, b::Thing};"),
    ];
    assert_eq!(
        import_circles(&circle),
        vec![vec!["m/a.rs".to_string(), "m/b.rs".into(), "m/c.rs".into()]],
        "the re-export leads to b.rs, not to the mod.rs that names it"
    );
    // Not a circle: mod.rs re-exports a child that uses only a sibling.
    let tree = vec![
        f("m/mod.rs", "mod a; mod b; pub use a::A; pub use b::B;"),
        f(
            "m/a.rs",
            "use super::b::B; // super::a in a comment\nlet s = \"crate::m::A\";",
        ),
        f("m/b.rs", "mod tests { use super::super::a::A; }"),
    ];
    let circles = import_circles(&tree);
    assert_eq!(
        circles,
        vec![vec!["m/a.rs".to_string(), "m/b.rs".into()]],
        "the test module's arrow counts"
    );
    let tree = vec![
        f("m/mod.rs", "mod a; mod b; pub use a::A; pub use b::B;"),
        f("m/a.rs", "use super::b::B;"),
        f("m/b.rs", "pub struct B; mod tests { use super::*; }"),
    ];
    assert!(import_circles(&tree).is_empty());
    // Through a module imported by name, a crate re-export and a char literal.
    let aliased = vec![
        f("n/mod.rs", "pub mod deep; pub(crate) use deep::inner::Item;"),
        f("n/deep/mod.rs", "pub mod inner;"),
        f(
            "n/deep/inner.rs",
            "use crate::user::helper; const Q: char = '\"'; pub struct Item;",
        ),
        f("user.rs", "use crate::n::deep; fn g(_: deep::inner::Item) {}"),
    ];
    assert_eq!(
        import_circles(&aliased),
        vec![vec!["n/deep/inner.rs".to_string(), "user.rs".into()]]
    );
    let via_reexport = vec![
        f("n/mod.rs", "pub mod deep; pub(crate) use deep::inner::Item;"),
        f("n/deep/mod.rs", "pub mod inner;"),
        f("n/deep/inner.rs", "use crate::user::helper; pub struct Item;"),
        f("user.rs", "use crate::n::Item;"),
    ];
    assert_eq!(
        import_circles(&via_reexport),
        vec![vec!["n/deep/inner.rs".to_string(), "user.rs".into()]],
        "pub(crate) use is followed to the file that defines the item"
    );
    // Inside render.
    let render = vec![
        f("render/plan/x.rs", "use crate::vk::Device;"),
        f(
            "render/frame/y.rs",
            "use crate::render::gpu::record::Recorder; fn f(_: ash::vk::Image) {}",
        ),
        f(
            "render/gpu/z.rs",
            "use crate::scene::{Scene, Strategy}; use crate::render::plan::FramePlan;",
        ),
        f(
            "render/gpu/ok.rs",
            "use crate::render::frame::passes::Pass; use crate::gpu_scene::camera::CubeFace;",
        ),
        // The plan reached through the module `render`, imported by name.
        f("render/mod.rs", "pub mod gpu; pub mod plan;"),
        f("render/plan/mod.rs", ""),
        f(
            "render/gpu/w.rs",
            "use crate::render; fn g(_: render::plan::FramePlan) {}",
        ),
    ];
    let bad = render_violations(&render);
    let named: Vec<&str> = bad.iter().map(|(_, p)| p.as_str()).collect();
    assert_eq!(
        named,
        [
            "vk::Device",
            "render::gpu::record::Recorder",
            "ash",
            "scene::Scene",
            "render::plan::FramePlan",
            "render::plan::FramePlan"
        ]
    );
}
