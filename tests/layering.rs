//! The library's layering, enforced: each layer uses only the layers below it, no two modules need
//! each other, and nothing in the library names what only the `tessera` program has (clap, winit,
//! env_logger). A comment saying "arrows point down" is a wish; this test makes it a rule.
//!
//! The check reads the source: every `crate::…` and `super::…` path outside `#[cfg(test)]` code
//! becomes an edge from the file's module to the deepest known module the path names. An edge from
//! a parent to its own child (the `mod` declaration, a re-export) is how Rust modules are built and
//! is not counted; every other edge is.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

/// The library's layers, lowest first. `rust_heap` stands beside them and may use none.
const LAYERS: [&str; 5] = ["geometry", "texture", "vk", "render", "scene"];
/// Crates only the binary depends on; the library must compile without them.
const BINARY_ONLY_CRATES: [&str; 3] = ["clap", "winit", "env_logger"];

/// `render::material` for `src/render/material.rs`, `render` for `src/render/mod.rs`.
fn module_path(src: &Path, file: &Path) -> Vec<String> {
    let relative = file.strip_prefix(src).unwrap().with_extension("");
    let mut parts: Vec<String> = relative
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if parts.last().map(String::as_str) == Some("mod") {
        parts.pop();
    }
    parts
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The source without line comments and without the unit-test module at its end.
fn code_of(text: &str) -> String {
    let without_tests = match text.find("#[cfg(test)]\nmod tests") {
        Some(at) => &text[..at],
        None => text,
    };
    without_tests
        .lines()
        .map(|line| match line.find("//") {
            Some(at) => &line[..at],
            None => line,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// Every path that starts with `crate::` or `super::` (chains of `super::` included), as segments.
fn paths_in(code: &str) -> Vec<(usize, Vec<String>)> {
    let mut found = Vec::new();
    let bytes = code.as_bytes();
    let mut i = 0;
    while i < code.len() {
        let rest = &code[i..];
        let starts_path = (rest.starts_with("crate::") || rest.starts_with("super::"))
            && (i == 0 || !(bytes[i - 1].is_ascii_alphanumeric() || bytes[i - 1] == b'_'));
        if !starts_path {
            i += rest.chars().next().map_or(1, char::len_utf8);
            continue;
        }
        let end = rest
            .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_' || c == ':'))
            .unwrap_or(rest.len());
        let segments = rest[..end]
            .split("::")
            .filter(|s| !s.is_empty())
            .map(str::to_string)
            .collect();
        found.push((i, segments));
        i += end.max(1);
    }
    found
}

/// The module a path names: resolved against the file's module, cut to the deepest known module.
fn resolve(from: &[String], path: &[String], modules: &BTreeSet<Vec<String>>) -> Vec<String> {
    // `super` in `a/b.rs` and in `a/b/mod.rs` (both module a::b) is `a`.
    let mut base: Vec<String> = Vec::new();
    let mut segments = path.iter().peekable();
    if path.first().map(String::as_str) == Some("crate") {
        segments.next();
    } else {
        base = from.to_vec();
        while segments.peek().map(|s| s.as_str()) == Some("super") {
            segments.next();
            base.pop();
        }
    }
    let mut target = base;
    for segment in segments {
        let mut deeper = target.clone();
        deeper.push(segment.clone());
        if modules.contains(&deeper) {
            target = deeper;
        } else {
            break;
        }
    }
    target
}

struct Library {
    /// module → (file, edges to other modules)
    modules: BTreeMap<Vec<String>, (PathBuf, BTreeSet<Vec<String>>)>,
    text: BTreeMap<Vec<String>, String>,
}

fn library() -> Library {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    // The binary (src/main.rs, src/cli/) is above the library and may use all of it.
    files.retain(|f| {
        let rel = f.strip_prefix(&src).unwrap();
        !(rel.starts_with("cli") || rel == Path::new("main.rs") || rel == Path::new("lib.rs"))
    });
    let known: BTreeSet<Vec<String>> = files.iter().map(|f| module_path(&src, f)).collect();
    let mut modules = BTreeMap::new();
    let mut text = BTreeMap::new();
    for file in files {
        let module = module_path(&src, &file);
        let code = code_of(&fs::read_to_string(&file).unwrap());
        let mut edges = BTreeSet::new();
        for (_, path) in paths_in(&code) {
            let target = resolve(&module, &path, &known);
            let parent_to_child = target.len() > module.len() && target.starts_with(&module);
            if target != module && !target.is_empty() && !parent_to_child {
                edges.insert(target);
            }
        }
        text.insert(module.clone(), code);
        modules.insert(module, (file, edges));
    }
    Library { modules, text }
}

fn rank(module: &[String]) -> Option<usize> {
    LAYERS
        .iter()
        .position(|l| module.first().map(String::as_str) == Some(*l))
}

#[test]
fn layers_use_only_the_layers_below_them() {
    let lib = library();
    let mut upward = Vec::new();
    for (module, (file, edges)) in &lib.modules {
        for target in edges {
            let allowed = match (rank(module), rank(target)) {
                (Some(from), Some(to)) => to <= from,
                // rust_heap uses nothing of the crate; nothing needs it but the binary and tests.
                _ => false,
            };
            if !allowed {
                upward.push(format!("{} uses {}", file.display(), target.join("::")));
            }
        }
    }
    assert!(
        upward.is_empty(),
        "upward or sideways uses:\n{}",
        upward.join("\n")
    );
}

#[test]
fn no_two_modules_need_each_other() {
    let lib = library();
    // Depth-first search for a cycle; report the first one found with its path.
    fn visit(
        node: &Vec<String>,
        lib: &Library,
        stack: &mut Vec<Vec<String>>,
        done: &mut BTreeSet<Vec<String>>,
    ) -> Option<Vec<Vec<String>>> {
        if let Some(at) = stack.iter().position(|m| m == node) {
            let mut cycle = stack[at..].to_vec();
            cycle.push(node.clone());
            return Some(cycle);
        }
        if done.contains(node) {
            return None;
        }
        stack.push(node.clone());
        if let Some((_, edges)) = lib.modules.get(node) {
            for next in edges {
                if let Some(cycle) = visit(next, lib, stack, done) {
                    return Some(cycle);
                }
            }
        }
        stack.pop();
        done.insert(node.clone());
        None
    }
    let mut done = BTreeSet::new();
    for module in lib.modules.keys() {
        if let Some(cycle) = visit(module, &lib, &mut Vec::new(), &mut done) {
            let names: Vec<String> = cycle.iter().map(|m| m.join("::")).collect();
            panic!("modules that need each other: {}", names.join(" → "));
        }
    }
}

#[test]
fn the_library_names_no_binary_only_crate() {
    let lib = library();
    let mut found = Vec::new();
    for (module, code) in &lib.text {
        for name in BINARY_ONLY_CRATES {
            let patterns = [format!("{name}::"), format!("use {name}")];
            if patterns.iter().any(|p| code.contains(p.as_str())) {
                found.push(format!("{} names {name}", module.join("::")));
            }
        }
    }
    assert!(found.is_empty(), "{}", found.join("\n"));
}

/// The checker itself: a hand-made upward edge and a hand-made cycle are found.
#[test]
fn the_checker_sees_what_it_is_meant_to() {
    let known: BTreeSet<Vec<String>> = [
        vec!["render".to_string()],
        vec!["render".to_string(), "material".to_string()],
        vec!["render".to_string(), "uniforms".to_string()],
        vec!["scene".to_string()],
    ]
    .into_iter()
    .collect();
    let from = vec!["render".to_string(), "material".to_string()];
    let code = "use super::uniforms::Material;\nfn f() { crate::scene::Scene::load(); }";
    let targets: Vec<Vec<String>> = paths_in(code)
        .into_iter()
        .map(|(_, p)| resolve(&from, &p, &known))
        .collect();
    assert_eq!(
        targets,
        vec![
            vec!["render".to_string(), "uniforms".to_string()],
            vec!["scene".to_string()]
        ]
    );
    assert!(rank(&targets[1]).unwrap() > rank(&from).unwrap());
    assert!(paths_in("my_crate::x; ensuper::y").is_empty());
}
