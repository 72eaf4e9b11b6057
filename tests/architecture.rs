//! The layering rules docs/architecture.md states, checked on the sources:
//! an import analysis of both crates (every `use` tree and every inline
//! `crate::`/`super::` path, with re-exports followed to the file that
//! defines the item).
//!
//! - no two files use each other, directly or around a loop;
//! - `mission/` and `report/` are plain Rust: no Bevy, nothing from `app/`,
//!   `cli` or `commands/`;
//! - in the core nothing reaches up the pipeline;
//! - no `Result<_, String>` outside clap's value parsers.

mod common;

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use common::root;

/// One crate's files: module path (`a::b`) → source without comments.
struct Crate {
    files: BTreeMap<String, String>,
    /// Module path → whether it is a folder module (`mod.rs`, `lib.rs`).
    folder: BTreeSet<String>,
}

fn strip_comments(src: &str) -> String {
    let mut out = String::with_capacity(src.len());
    let b = src.as_bytes();
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'/' && b.get(i + 1) == Some(&b'/') {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
        } else if b[i] == b'/' && b.get(i + 1) == Some(&b'*') {
            i += 2;
            while i + 1 < b.len() && !(b[i] == b'*' && b[i + 1] == b'/') {
                i += 1;
            }
            i += 2;
        } else if b[i] == b'"' {
            // String literals: skipped (paths in messages are not imports).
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

fn read_crate(root: &Path) -> Crate {
    let mut files = BTreeMap::new();
    let mut folder = BTreeSet::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
                continue;
            }
            if p.extension().is_none_or(|x| x != "rs") {
                continue;
            }
            let rel: Vec<String> = p
                .strip_prefix(root)
                .unwrap()
                .with_extension("")
                .components()
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .collect();
            let (module, is_folder) = match rel.last().map(String::as_str) {
                Some("mod") => (rel[..rel.len() - 1].join("::"), true),
                Some("lib") | Some("main") if rel.len() == 1 => (String::new(), true),
                _ => (rel.join("::"), false),
            };
            if rel.len() == 1 && rel[0] == "main" {
                // The binary: its own crate root; not part of the library.
                continue;
            }
            if is_folder {
                folder.insert(module.clone());
            }
            let mut src = strip_comments(&std::fs::read_to_string(&p).unwrap());
            // A file's unit tests (at its end) may use any layer.
            if let Some(t) = src.find("#[cfg(test)]\nmod tests") {
                src.truncate(t);
            }
            files.insert(module, src);
        }
    }
    Crate { files, folder }
}

/// The full paths a `use` tree names (`a::{b, c::d}` → `a::b`, `a::c::d`).
fn expand_use(tree: &str) -> Vec<String> {
    fn go(prefix: &str, s: &str, out: &mut Vec<String>) {
        let s = s.trim();
        if let Some(open) = s.find('{') {
            let head = s[..open].trim().trim_end_matches("::");
            let inner = &s[open + 1..s.rfind('}').unwrap()];
            let base = join(prefix, head);
            let mut depth = 0;
            let mut start = 0;
            for (i, ch) in inner.char_indices() {
                match ch {
                    '{' => depth += 1,
                    '}' => depth -= 1,
                    ',' if depth == 0 => {
                        go(&base, &inner[start..i], out);
                        start = i + 1;
                    }
                    _ => {}
                }
            }
            go(&base, &inner[start..], out);
        } else if !s.is_empty() {
            let s = s.split(" as ").next().unwrap().trim();
            out.push(join(prefix, s));
        }
    }
    fn join(a: &str, b: &str) -> String {
        match (a.is_empty(), b.is_empty()) {
            (true, _) => b.to_string(),
            (_, true) => a.to_string(),
            _ => format!("{a}::{b}"),
        }
    }
    let mut out = Vec::new();
    go("", tree, &mut out);
    out
}

/// Every path a file names: its `use` trees and inline `crate::`,
/// `super::`, `self::` paths (and external crates' first segments).
fn paths_in(src: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = src;
    // `use` statements (also `pub use`, `pub(crate) use`).
    while let Some(i) = rest.find("use ") {
        let before = rest[..i].chars().last();
        let after = &rest[i + 4..];
        rest = after;
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
            continue;
        }
        let Some(end) = after.find(';') else { break };
        let tree = &after[..end];
        if tree.contains('\n') && !tree.contains('{') {
            // Not a use statement (e.g. "use" inside an identifier run).
            continue;
        }
        out.extend(expand_use(tree));
    }
    // Inline paths.
    let b = src.as_bytes();
    for key in ["crate::", "super::", "self::"] {
        let mut from = 0;
        while let Some(k) = src[from..].find(key) {
            let i = from + k;
            from = i + key.len();
            if i > 0 && (b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_' || b[i - 1] == b':') {
                continue;
            }
            let mut j = i;
            while j < b.len() && (b[j].is_ascii_alphanumeric() || b[j] == b'_' || b[j] == b':') {
                j += 1;
            }
            out.push(src[i..j].trim_end_matches(':').to_string());
        }
    }
    out
}

impl Crate {
    /// The module a path from file `from` refers to, following a folder
    /// module's `pub use` re-exports to the file that defines the item.
    fn resolve(&self, from: &str, path: &str) -> Option<String> {
        self.resolve_at(from, path, 0)
    }

    fn resolve_at(&self, from: &str, path: &str, depth: usize) -> Option<String> {
        let segs: Vec<&str> = path.split("::").filter(|s| !s.is_empty()).collect();
        let mut here: Vec<String> = if from.is_empty() { vec![] } else { from.split("::").map(String::from).collect() };
        // `super` is relative to the module containing this one.
        let mut it = segs.iter().peekable();
        match it.peek().copied() {
            Some(&"crate") => {
                here.clear();
                it.next();
            }
            Some(&"super") | Some(&"self") => {
                while let Some(&&s) = it.peek() {
                    if s == "super" {
                        here.pop();
                    } else if s != "self" {
                        break;
                    }
                    it.next();
                }
            }
            _ => return None,
        }
        let mut module = here.join("::");
        for s in it {
            let next = if module.is_empty() { s.to_string() } else { format!("{module}::{s}") };
            if self.files.contains_key(&next) {
                module = next;
            } else {
                // An item of `module`: a folder module's re-export?
                if self.folder.contains(&module)
                    && depth < 8
                    && let Some(m) = self.reexport(&module, s, depth + 1)
                {
                    return Some(m);
                }
                break;
            }
        }
        Some(module)
    }

    /// Which submodule of folder module `module` defines the item `name`
    /// it re-exports (`pub use sub::name`, `pub use sub::*`).
    fn reexport(&self, module: &str, name: &str, depth: usize) -> Option<String> {
        let src = &self.files[module];
        for path in paths_in(src) {
            let tail = path.rsplit("::").next().unwrap_or("");
            if tail != name && tail != "*" {
                continue;
            }
            let Some(target) = self.resolve_at(module, &format!("self::{path}"), depth) else { continue };
            if target == module {
                continue;
            }
            if tail == name || defines(&self.files[&target], name) {
                return Some(target);
            }
        }
        None
    }
}

fn defines(src: &str, name: &str) -> bool {
    ["struct", "enum", "fn", "const", "type", "trait", "static", "mod"]
        .iter()
        .any(|k| src.contains(&format!("pub {k} {name}")) || src.contains(&format!("pub {k} {name}<")))
}

/// File → the files it uses (none of its own ancestors: a folder module
/// is where its children's re-exports and shared items live).
fn edges(c: &Crate) -> BTreeMap<String, BTreeSet<String>> {
    let mut g = BTreeMap::new();
    for (m, src) in &c.files {
        let mut to = BTreeSet::new();
        for p in paths_in(src) {
            if let Some(t) = c.resolve(m, &p) {
                let ancestor = t.is_empty() || m == &t || m.starts_with(&format!("{t}::"));
                if !ancestor {
                    to.insert(t);
                }
            }
        }
        g.insert(m.clone(), to);
    }
    g
}

/// The loops of `g` (strongly connected sets of more than one file).
fn loops(g: &BTreeMap<String, BTreeSet<String>>) -> Vec<Vec<String>> {
    // Tarjan.
    struct T<'a> {
        g: &'a BTreeMap<String, BTreeSet<String>>,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        on: BTreeSet<&'a str>,
        out: Vec<Vec<String>>,
    }
    fn visit<'a>(t: &mut T<'a>, v: &'a str) {
        let i = t.index.len();
        t.index.insert(v, i);
        t.low.insert(v, i);
        t.stack.push(v);
        t.on.insert(v);
        for w in t.g.get(v).into_iter().flatten() {
            let w = w.as_str();
            if !t.g.contains_key(w) {
                continue;
            }
            if !t.index.contains_key(w) {
                visit(t, w);
                let lw = t.low[w];
                let lv = t.low.get_mut(v).unwrap();
                *lv = (*lv).min(lw);
            } else if t.on.contains(w) {
                let iw = t.index[w];
                let lv = t.low.get_mut(v).unwrap();
                *lv = (*lv).min(iw);
            }
        }
        if t.low[v] == t.index[v] {
            let mut comp = Vec::new();
            while let Some(w) = t.stack.pop() {
                t.on.remove(w);
                comp.push(w.to_string());
                if w == v {
                    break;
                }
            }
            if comp.len() > 1 {
                comp.sort();
                t.out.push(comp);
            }
        }
    }
    let mut t = T { g, index: BTreeMap::new(), low: BTreeMap::new(), stack: vec![], on: BTreeSet::new(), out: vec![] };
    for v in g.keys() {
        if !t.index.contains_key(v.as_str()) {
            visit(&mut t, v);
        }
    }
    t.out
}

#[test]
fn the_analysis_sees_uses_through_re_exports() {
    let mut files = BTreeMap::new();
    files.insert(String::new(), "pub mod a; pub mod v;".to_string());
    files.insert("a".into(), "use crate::v::Thing; fn f() { crate::v::b::g(); }".into());
    files.insert("v".into(), "pub mod s; pub mod b; pub use s::*;".into());
    files.insert("v::s".into(), "pub struct Thing;".into());
    files.insert("v::b".into(), "use super::{s::Thing, super::a}; pub fn g() {}".into());
    let folder = [String::new(), "v".to_string()].into_iter().collect();
    let c = Crate { files, folder };
    let g = edges(&c);
    assert_eq!(g["a"], ["v::b".to_string(), "v::s".to_string()].into_iter().collect());
    assert_eq!(g["v::b"], ["a".to_string(), "v::s".to_string()].into_iter().collect());
    assert_eq!(loops(&g), vec![vec!["a".to_string(), "v::b".to_string()]]);
}

#[test]
fn no_two_files_use_each_other_directly_or_around_a_loop() {
    for dir in ["src", "crates/bto-core/src"] {
        let c = read_crate(&root().join(dir));
        assert!(c.files.len() > 10, "{dir}: read {} files", c.files.len());
        let g = edges(&c);
        let l = loops(&g);
        let within: Vec<Vec<String>> = l
            .iter()
            .map(|set| {
                let mut e = Vec::new();
                for a in set {
                    e.extend(g[a].iter().filter(|b| set.contains(b)).map(|b| format!("{a} → {b}")));
                }
                e
            })
            .collect();
        assert!(l.is_empty(), "{dir}: files that use each other: {within:?}");
    }
}

#[test]
fn the_model_and_the_reports_know_nothing_of_bevy_the_app_or_the_cli() {
    let c = read_crate(&root().join("src"));
    let g = edges(&c);
    let mut seen = 0;
    for (m, to) in &g {
        if !(m.starts_with("mission") || m.starts_with("report")) {
            continue;
        }
        seen += 1;
        for t in to {
            assert!(!(t.starts_with("app") || t == "cli" || t.starts_with("commands") || t == "plots"), "{m} uses {t}");
        }
        let src = &c.files[m];
        assert!(!src.contains("bevy"), "{m} uses Bevy");
    }
    assert!(seen >= 8, "read {seen} mission and report files");
}

#[test]
fn nothing_in_the_core_reaches_up_the_pipeline() {
    // Lowest first; a module may use those at its level or below.
    let levels: [&[&str]; 9] = [
        &["geom", "kd", "par", "stats"],
        &["cloud", "geo"],
        &["world"],
        &["plan"],
        &["smooth"],
        &["pipeline"],
        &["scene"],
        &["vehicle"],
        &["experiments"],
    ];
    let level = |m: &str| {
        let top = m.split("::").next().unwrap();
        levels.iter().position(|l| l.contains(&top)).unwrap_or_else(|| panic!("{top} has no level"))
    };
    let c = read_crate(&root().join("crates/bto-core/src"));
    let mut up = Vec::new();
    for (m, to) in edges(&c) {
        if m.is_empty() {
            continue;
        }
        up.extend(to.into_iter().filter(|t| level(t) > level(&m)).map(|t| format!("{m} → {t}")));
    }
    assert!(up.is_empty(), "the core reaches up the pipeline: {up:?}");
}

#[test]
fn no_strings_as_errors() {
    for dir in ["src", "crates/bto-core/src"] {
        let c = read_crate(&root().join(dir));
        for (m, src) in &c.files {
            let flat: String = src.split_whitespace().collect();
            for (i, _) in flat.match_indices("Result<") {
                let rest = &flat[i..];
                let end = rest.find('>').unwrap_or(rest.len());
                let args = &rest[..end];
                // clap's value parsers (in `cli`) must return `Result<T, String>`.
                assert!(!args.ends_with(",String") || m == "cli", "{dir}/{m}: {args}>");
            }
        }
    }
}

#[test]
fn every_test_file_uses_the_one_helper_module() {
    let mut n = 0;
    for e in std::fs::read_dir(root().join("tests")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_none_or(|x| x != "rs") {
            continue;
        }
        n += 1;
        let src = strip_comments(&std::fs::read_to_string(&p).unwrap());
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        assert!(src.contains("mod common;"), "{name} does not use tests/common");
        for helper in ["bin", "tmp", "tmp_dir", "root", "assets"] {
            assert!(!src.contains(&format!("fn {helper}(")), "{name} defines its own {helper}()");
        }
    }
    assert!(n >= 10, "read {n} test files");
}
