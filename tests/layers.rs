//! The floors of `ARCHITECTURE.md`, checked from the source: a module may
//! use its own floor and those below it, never one above; and the folders
//! of `src/` use each other without a circle. Read from every `crate::`
//! and `super::` path in non-test code.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The floors, lowest first.
const FLOORS: [&str; 8] = [
    "cloth", "io", "batch", "study", "store", "session", "server", "cli",
];

fn floor(module: &str) -> Option<usize> {
    FLOORS.iter().position(|f| *f == module)
}

/// One source file and its module path (`cloth::contact::spec`, or
/// `cloth::contact` for a `mod.rs`).
struct Source {
    path: PathBuf,
    module: Vec<String>,
    text: String,
}

fn sources(root: &Path) -> Vec<Source> {
    let mut out = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).expect("read src") {
            let path = entry.expect("entry").path();
            if path.is_dir() {
                stack.push(path);
                continue;
            }
            if path.extension().is_none_or(|e| e != "rs") {
                continue;
            }
            let rel = path.strip_prefix(root).expect("under src");
            let parts: Vec<String> = rel
                .iter()
                .map(|p| p.to_string_lossy().trim_end_matches(".rs").to_string())
                .collect();
            if parts.len() == 1 {
                continue; // lib.rs, main.rs: the crate root
            }
            let mut module = parts;
            if module.last().is_some_and(|m| m == "mod") {
                module.pop();
            }
            let text = std::fs::read_to_string(&path).expect("read");
            out.push(Source { path, module, text });
        }
    }
    out
}

/// The code of a file before its test module, without comments.
fn code(text: &str) -> impl Iterator<Item = &str> {
    text.lines()
        .take_while(|l| !l.starts_with("#[cfg(test)]"))
        .map(|l| l.split("//").next().unwrap_or(""))
}

/// Every path a line names after `crate::` or `super::`, resolved from
/// `module` to a path from the crate root.
fn paths_in(line: &str, module: &[String]) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let bytes = line.as_bytes();
    let mut i = 0;
    while i < line.len() {
        let rest = &line[i..];
        let at_word_start = i == 0
            || !(bytes[i - 1].is_ascii_alphanumeric()
                || bytes[i - 1] == b'_'
                || bytes[i - 1] == b':');
        let (mut base, mut tail) = if at_word_start && rest.starts_with("crate::") {
            (Vec::new(), &rest["crate::".len()..])
        } else if at_word_start && rest.starts_with("super::") {
            // A mod.rs is its folder's module: `super` is one up from it;
            // any other file's `super` is its folder.
            let mut m = module.to_vec();
            m.pop();
            (m, &rest["super::".len()..])
        } else {
            i += rest.chars().next().map_or(1, char::len_utf8);
            continue;
        };
        while let Some(t) = tail.strip_prefix("super::") {
            base.pop();
            tail = t;
        }
        // Identifiers joined by `::`; a `{...}` group gives one path per
        // entry (its first identifier).
        let ident = |t: &str| -> usize {
            t.find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
                .unwrap_or(t.len())
        };
        loop {
            let n = ident(tail);
            if n == 0 {
                break;
            }
            base.push(tail[..n].to_string());
            match tail[n..].strip_prefix("::") {
                Some(t) => tail = t,
                None => break,
            }
        }
        if let Some(group) = tail.strip_prefix('{') {
            let group = group.split('}').next().unwrap_or("");
            for entry in group.split(',') {
                let entry = entry.trim();
                let n = ident(entry);
                if n > 0 && entry != "self" {
                    let mut p = base.clone();
                    p.push(entry[..n].to_string());
                    out.push(p);
                }
            }
            i += 1;
            continue;
        }
        out.push(base);
        i += 1;
    }
    out
}

/// Imports that go up a floor: (file, line, what it names).
fn upward(src: &Path, sources: &[Source]) -> Vec<String> {
    let mut bad = Vec::new();
    for s in sources {
        let own = floor(&s.module[0]);
        for (n, line) in code(&s.text).enumerate() {
            for p in paths_in(line, &s.module) {
                let Some(top) = p.first() else { continue };
                if let (Some(own), Some(to)) = (own, floor(top))
                    && to > own
                {
                    bad.push(format!(
                        "{}:{}: the {} floor uses {} (a floor above): {}",
                        s.path.strip_prefix(src).unwrap_or(&s.path).display(),
                        n + 1,
                        FLOORS[own],
                        p.join("::"),
                        line.trim()
                    ));
                }
            }
        }
    }
    bad
}

/// The file (relative to `src/`) that a module path names: the deepest
/// `.rs` file or folder `mod.rs` along it, following a folder's `pub use`
/// re-exports to the file that defines the item.
fn file_of(
    src: &Path,
    p: &[String],
    items: &BTreeMap<String, BTreeMap<String, String>>,
) -> Option<String> {
    let mut dir = String::new();
    let mut i = 0;
    while i < p.len() {
        let seg = &p[i];
        let base = if dir.is_empty() {
            seg.clone()
        } else {
            format!("{dir}/{seg}")
        };
        if src.join(format!("{base}.rs")).is_file() {
            return Some(format!("{base}.rs"));
        }
        if src.join(&base).is_dir() {
            dir = base;
            i += 1;
            continue;
        }
        // An item of the folder's mod.rs, perhaps re-exported from a child.
        let child = items.get(&dir).and_then(|m| m.get(seg));
        match child {
            Some(c) if src.join(format!("{dir}/{c}.rs")).is_file() => {
                return Some(format!("{dir}/{c}.rs"));
            }
            Some(c) if src.join(format!("{dir}/{c}")).is_dir() => {
                dir = format!("{dir}/{c}");
                i += 1;
                continue;
            }
            _ => break,
        }
    }
    (!dir.is_empty()).then(|| format!("{dir}/mod.rs"))
}

/// Each folder's re-exports: item name -> the child module it comes from,
/// from `pub use child::{A, B};` lines of its mod.rs.
fn reexports(sources: &[Source], src: &Path) -> BTreeMap<String, BTreeMap<String, String>> {
    let mut out: BTreeMap<String, BTreeMap<String, String>> = BTreeMap::new();
    for s in sources.iter().filter(|s| s.path.ends_with("mod.rs")) {
        for line in code(&s.text) {
            let Some(rest) = line.trim().strip_prefix("pub use ") else {
                continue;
            };
            let Some((child, items)) = rest.split_once("::") else {
                continue;
            };
            let items = items
                .trim_end_matches(';')
                .trim_matches(|c| c == '{' || c == '}');
            for item in items.split(',') {
                let name = item.split(" as ").last().unwrap_or("").trim();
                if !name.is_empty() {
                    out.entry(s.folder_module(src))
                        .or_default()
                        .insert(name.to_string(), child.trim().to_string());
                }
            }
        }
    }
    out
}

impl Source {
    /// The folder this file's module is (for a mod.rs) or sits in.
    fn folder_module(&self, src: &Path) -> String {
        let rel = self.path.strip_prefix(src).unwrap_or(&self.path);
        rel.parent()
            .map(|p| p.to_string_lossy().into_owned())
            .unwrap_or_default()
    }
}

/// A circle of file uses that passes through more than one folder.
fn folder_crossing_circle(src: &Path, sources: &[Source]) -> Option<Vec<String>> {
    let items = reexports(sources, src);
    let mut edges: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for s in sources {
        let from = s
            .path
            .strip_prefix(src)
            .unwrap_or(&s.path)
            .to_string_lossy()
            .into_owned();
        for line in code(&s.text) {
            for p in paths_in(line, &s.module) {
                if let Some(to) = file_of(src, &p, &items)
                    && to != from
                {
                    edges.entry(from.clone()).or_default().insert(to);
                }
            }
        }
    }
    let folder = |f: &str| f.rsplit_once('/').map_or("", |(d, _)| d).to_string();
    // For each edge u -> v, look for a way back from v to u.
    for (u, vs) in &edges {
        for v in vs {
            let mut seen = BTreeSet::new();
            let mut stack = vec![(v.clone(), vec![u.clone(), v.clone()])];
            while let Some((n, path)) = stack.pop() {
                if &n == u {
                    let folders: BTreeSet<String> = path.iter().map(|f| folder(f)).collect();
                    if folders.len() > 1 {
                        return Some(path);
                    }
                    continue;
                }
                if !seen.insert(n.clone()) {
                    continue;
                }
                for m in edges.get(&n).into_iter().flatten() {
                    let mut p = path.clone();
                    p.push(m.clone());
                    stack.push((m.clone(), p));
                }
            }
        }
    }
    None
}

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

#[test]
fn no_floor_uses_one_above_it() {
    let src = src();
    let all = sources(&src);
    assert!(all.len() > 50, "read the sources: {}", all.len());
    for s in &all {
        assert!(
            floor(&s.module[0]).is_some(),
            "{} is on no floor of ARCHITECTURE.md",
            s.path.display()
        );
    }
    let bad = upward(&src, &all);
    assert!(bad.is_empty(), "imports that go up:\n{}", bad.join("\n"));
}

#[test]
fn no_circle_of_imports_crosses_a_folder() {
    let src = src();
    let all = sources(&src);
    if let Some(c) = folder_crossing_circle(&src, &all) {
        panic!("a circle of imports across folders: {}", c.join(" -> "));
    }
}

/// The checker itself finds what it is for.
#[test]
fn the_checker_reads_crate_and_super_paths() {
    let m = |s: &str| s.split("::").map(String::from).collect::<Vec<_>>();
    assert_eq!(
        paths_in("use crate::server::ApiError;", &m("cloth::sim")),
        vec![m("server::ApiError")]
    );
    assert_eq!(
        paths_in(
            "use crate::cloth::contact::{Obstacle, spec};",
            &m("io::xyz")
        ),
        vec![m("cloth::contact::Obstacle"), m("cloth::contact::spec")]
    );
    assert_eq!(
        paths_in("use super::super::mesh::Mesh;", &m("cloth::contact::spec")),
        vec![m("cloth::mesh::Mesh")]
    );
    assert_eq!(
        paths_in("let x = super::spec::Thing::new();", &m("cloth::contact")),
        vec![m("cloth::spec::Thing::new")]
    );
    assert!(paths_in("let supercrate::x = 1; // crate::server", &m("cloth::sim")).len() <= 1);
    // A folder's re-export leads to the file that defines the item.
    let items = reexports(&sources(&src()), &src());
    assert_eq!(
        file_of(&src(), &m("cloth::Params"), &items).as_deref(),
        Some("cloth/params.rs")
    );
    assert_eq!(
        file_of(&src(), &m("cloth::contact::Contact"), &items).as_deref(),
        Some("cloth/contact/mod.rs")
    );
    let fake = Source {
        path: src().join("cloth/fake.rs"),
        module: m("cloth::fake"),
        text: "use crate::session::Registry;\n".into(),
    };
    assert_eq!(
        upward(&src(), &[fake]).len(),
        1,
        "an upward import is caught"
    );
}
