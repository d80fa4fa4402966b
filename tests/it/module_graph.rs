//! No import cycle between modules: in each crate (`src/`, `crates/lumberjack-core/src/`),
//! the modules under one parent (the crate's top-level modules; `service::*`; `search::*`;
//! ...) must form a directed acyclic graph, so that every layer uses only those below it.
//!
//!     cargo nextest run --cargo-profile test-release -E 'test(/^module_graph::/)' --no-capture
//!
//! prints every layer's edges and fails on a cycle, naming each edge's file and line.
//!
//! An edge `a -> b` is a path in `a` (or in a file below it) that names something in `b` (or
//! below it): `use crate::b::..`, `use super::b::..`, `crate::b::f()`, `super::b::T`, use
//! trees included. A path through a parent's `pub use` counts for the module that defines the
//! item (`super::Meter` in `search::exact` is `search::budget`). Not edges: the parent's
//! `mod` declarations and re-exports (a facade is not a dependency), comments, strings, and
//! anything under `#[cfg(test)]`. Paths into other crates cannot form a cycle (cargo refuses
//! those) and are left out.
//!
//! The independent check (`service::verify`) has a rule of its own: it names nothing of the
//! core but its geometry and model, nothing of this crate but itself and the wire's types, so
//! that the search, the separation and the trajectory generator cannot share a bug with it
//! (`cargo nextest run --cargo-profile test-release -E 'test(/^module_graph::the_verify/)'`).
//!
//! Self-contained on purpose (no `cargo modules` to install in CI): a small tokenizer, enough
//! for this code base's Rust (no `#[path]` modules, no inline non-test modules).

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The crates checked: a name for messages and their source root.
const CRATES: [(&str, &str); 2] = [
    ("lumberjack", "src"),
    ("lumberjack-core", "crates/lumberjack-core/src"),
];

#[test]
fn no_import_cycle_between_modules() {
    let mut report = String::new();
    for (name, root) in CRATES {
        let graph = crate_graph(root);
        println!("{}", graph.describe(name));
        for cycle in graph.cycles() {
            report.push_str(&graph.explain(name, &cycle));
        }
    }
    assert!(
        report.is_empty(),
        "import cycles between modules:\n{report}"
    );
}

/// What the independent check may name: of the core, these modules; of this crate, itself
/// and these (the wire's types).
const VERIFY_MAY_USE_CORE: [&str; 2] = ["geometry", "model"];
const VERIFY_MAY_USE_CRATE: [&[&str]; 2] = [&["service", "verify"], &["wire"]];

/// Each path of the verify's files (`(path under src/service/verify, text)`, tests left out)
/// that names something it may not, with its file and line.
fn verify_trespasses(files: &[(PathBuf, String)]) -> Vec<String> {
    let modules: BTreeSet<ModPath> = files
        .iter()
        .filter_map(|(rel, _)| {
            let mut m: ModPath = vec!["service".into()];
            m.extend(module_of(&Path::new("verify").join(rel))?);
            Some(m)
        })
        .collect();
    let mut out = Vec::new();
    for (rel, text) in files {
        let mut module: ModPath = vec!["service".into()];
        let Some(m) = module_of(&Path::new("verify").join(rel)) else {
            continue;
        };
        module.extend(m);
        let parsed = parse_file(rel.display().to_string(), module.clone(), text);
        for (path, line) in &parsed.refs {
            let ok = match path.first().map(String::as_str) {
                Some("lumberjack_core") => path
                    .get(1)
                    .is_some_and(|m| VERIFY_MAY_USE_CORE.contains(&m.as_str())),
                _ => match absolute(&modules, &module, path) {
                    // Another crate (std, thiserror), or a name of the file's own scope.
                    None => !matches!(path[0].as_str(), "crate" | "super" | "$crate"),
                    Some(abs) => VERIFY_MAY_USE_CRATE.iter().any(|p| {
                        abs.len() >= p.len() && abs.iter().zip(p.iter()).all(|(a, b)| a == b)
                    }),
                },
            };
            if !ok {
                out.push(format!("{}:{line}: {}", parsed.file, path.join("::")));
            }
        }
    }
    out
}

#[test]
fn the_verify_imports_nothing_from_the_search_or_the_trajectory_generator() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/service/verify");
    let mut files = Vec::new();
    collect_rs(&dir, &dir, &mut files);
    assert!(files.len() >= 2, "no sources under {}", dir.display());
    let trespasses = verify_trespasses(&files);
    assert!(
        trespasses.is_empty(),
        "the independent check names what it may not:\n{}",
        trespasses.join("\n")
    );
}

#[test]
fn the_verify_rule_sees_uses_paths_and_climbs() {
    let files = [
        (
            "mod.rs",
            "mod request;\nuse lumberjack_core::geometry::PointNm;\nuse crate::wire::AdvisoryDto;\n\
             use lumberjack_core::{model::Conflict, search::Budget};\n\
             fn f() { lumberjack_core::trajectory::generate(); super::pool::go(); }\n\
             #[cfg(test)]\nmod tests { use lumberjack_core::anytime::solve_anytime; }",
        ),
        (
            "request.rs",
            "use super::Track;\nuse crate::service::registry::Log;\nfn g() { crate::wire::f(); }",
        ),
    ];
    let files: Vec<(PathBuf, String)> = files
        .iter()
        .map(|(p, t)| (PathBuf::from(p), (*t).to_owned()))
        .collect();
    let got = verify_trespasses(&files);
    assert_eq!(
        got,
        [
            "mod.rs:4: lumberjack_core::search::Budget",
            "mod.rs:5: lumberjack_core::trajectory::generate",
            "mod.rs:5: super::pool::go",
            "request.rs:2: crate::service::registry::Log",
        ]
    );
}

// ------------------------------------------------------------------- the checker's own tests

/// A graph from in-memory files (path under `src/`, text).
fn graph_of(files: &[(&str, &str)]) -> Graph {
    let files: Vec<(PathBuf, String)> = files
        .iter()
        .map(|(p, t)| (PathBuf::from(p), (*t).to_owned()))
        .collect();
    Graph::build(&files)
}

fn cycle_sets(g: &Graph) -> Vec<(String, Vec<String>)> {
    g.cycles()
        .into_iter()
        .map(|c| (module_name(&c.parent), c.members))
        .collect()
}

#[test]
fn finds_a_cycle_through_use_trees_super_and_expression_paths() {
    let g = graph_of(&[
        ("lib.rs", "pub mod a; pub mod b; pub mod c; pub mod d;"),
        ("a.rs", "use crate::{b::{self, B}, d};\nfn f() { b::g(); }"),
        ("b.rs", "fn g() -> super::c::C { todo!() }"),
        ("c/mod.rs", "pub mod inner;\nstatic X: u8 = crate::a::Y;"),
        ("c/inner.rs", "use crate::d::D;"),
        ("d.rs", "pub struct D;"),
    ]);
    assert_eq!(
        cycle_sets(&g),
        [(
            "crate".to_owned(),
            vec!["a".to_owned(), "b".to_owned(), "c".to_owned()]
        )]
    );
    let text = g.explain("t", &g.cycles()[0]);
    assert!(text.contains("a -> b -> c -> a"), "{text}");
    assert!(text.contains("b -> c: b.rs:1"), "{text}");
    assert!(text.contains("c -> a: c/mod.rs:2"), "{text}");
}

#[test]
fn test_code_comments_and_strings_are_not_edges() {
    let g = graph_of(&[
        ("lib.rs", "pub mod a; pub mod b;"),
        ("a.rs", "use crate::b::B;"),
        (
            "b.rs",
            r##"//! See [`a`](crate::a::A) and crate::a::A.
            /* use crate::a; /* nested */ crate::a::A */
            const S: &str = "crate::a::A"; const R: &str = r#"use crate::a::A;"#;
            const C: char = '"'; fn f<'x>(s: &'x str) -> &'x str { s }
            #[cfg(test)]
            mod tests { use crate::a::A; fn t() { crate::a::f() } }
            #[cfg(test)]
            use crate::a::A;
            #[cfg(test)]
            mod more;"##,
        ),
        ("b/more.rs", "use crate::a::A;"),
    ]);
    assert!(g.cycles().is_empty(), "{:?}", cycle_sets(&g));
    assert_eq!(
        g.layers[&Vec::new()].len(),
        1,
        "only a -> b: {:?}",
        g.layers
    );
}

#[test]
fn a_parent_facade_is_no_cycle_and_re_exports_resolve_to_their_module() {
    let g = graph_of(&[
        ("lib.rs", "pub mod search;"),
        (
            "search/mod.rs",
            "pub mod budget; pub mod exact;\npub use budget::{Budget, Meter as M};\n\
             pub use exact::exact;\npub struct Solution;",
        ),
        ("search/budget.rs", "pub struct Budget; pub struct Meter;"),
        (
            "search/exact.rs",
            "use super::{M, Solution};\nfn f(b: &super::Budget) {}",
        ),
    ]);
    assert!(g.cycles().is_empty(), "{:?}", cycle_sets(&g));
    let search = &g.layers[&vec!["search".to_owned()]];
    let edges: Vec<_> = search.keys().collect();
    assert_eq!(edges, [&("exact".to_owned(), "budget".to_owned())]);
    // A cycle through the re-export is one.
    let g = graph_of(&[
        ("lib.rs", "pub mod search;"),
        (
            "search/mod.rs",
            "pub mod budget; pub mod exact; pub use exact::E;",
        ),
        ("search/budget.rs", "use super::E;"),
        ("search/exact.rs", "use super::budget::B; pub struct E;"),
    ]);
    assert_eq!(
        cycle_sets(&g),
        [(
            "crate::search".to_owned(),
            vec!["budget".to_owned(), "exact".to_owned()]
        )]
    );
}

// ------------------------------------------------------------------------------ the checker

/// A module's path below its crate root (`[]` is the root).
type ModPath = Vec<String>;

fn module_name(m: &[String]) -> String {
    std::iter::once("crate")
        .chain(m.iter().map(String::as_str))
        .collect::<Vec<_>>()
        .join("::")
}

/// Where an edge was seen: file (relative to the crate root), line, the path as written.
#[derive(Debug, Clone)]
struct Seen {
    file: String,
    line: usize,
    path: String,
}

/// Per parent module, the edges between its children: `(from, to) -> first place seen`.
#[derive(Debug, Default)]
struct Graph {
    layers: BTreeMap<ModPath, BTreeMap<(String, String), Seen>>,
}

/// The modules of one strongly connected component under `parent`, sorted.
#[derive(Debug)]
struct Cycle {
    parent: ModPath,
    members: Vec<String>,
}

/// The graph of the crate whose sources are under `root` (relative to the repository).
fn crate_graph(root: &str) -> Graph {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join(root);
    let mut files = Vec::new();
    collect_rs(&dir, &dir, &mut files);
    assert!(files.len() > 3, "no sources under {}", dir.display());
    let mut graph = Graph::build(&files);
    // Name files from the repository's root in messages.
    for edges in graph.layers.values_mut() {
        for seen in edges.values_mut() {
            seen.file = format!("{root}/{}", seen.file);
        }
    }
    graph
}

fn collect_rs(root: &Path, dir: &Path, out: &mut Vec<(PathBuf, String)>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("dir entry").path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            collect_rs(root, &p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            let text = std::fs::read_to_string(&p).expect("utf-8 source");
            out.push((p.strip_prefix(root).expect("below root").to_owned(), text));
        }
    }
}

/// `lib.rs` -> `[]`, `a.rs` and `a/mod.rs` -> `[a]`, `a/b.rs` -> `[a, b]`; `None` for
/// `main.rs` (the binary is a crate of its own).
fn module_of(rel: &Path) -> Option<ModPath> {
    let mut parts: Vec<String> = rel
        .iter()
        .map(|s| s.to_string_lossy().into_owned())
        .collect();
    let file = parts.pop()?;
    match file.as_str() {
        "main.rs" if parts.is_empty() => None,
        "lib.rs" if parts.is_empty() => Some(parts),
        "mod.rs" => Some(parts),
        f => {
            parts.push(f.strip_suffix(".rs")?.to_owned());
            Some(parts)
        }
    }
}

/// One parsed file: its module, its references, its `pub use` aliases, the test modules it
/// declares out of line.
struct Parsed {
    file: String,
    module: ModPath,
    refs: Vec<(Vec<String>, usize)>,
    reexports: Vec<(String, Vec<String>)>,
    test_modules: Vec<String>,
}

impl Graph {
    fn build(files: &[(PathBuf, String)]) -> Graph {
        let parsed: Vec<Parsed> = files
            .iter()
            .filter_map(|(rel, text)| {
                let module = module_of(rel)?;
                Some(parse_file(rel.display().to_string(), module, text))
            })
            .collect();
        let test_only: Vec<ModPath> = parsed
            .iter()
            .flat_map(|p| {
                p.test_modules.iter().map(|t| {
                    let mut m = p.module.clone();
                    m.push(t.clone());
                    m
                })
            })
            .collect();
        let parsed: Vec<Parsed> = parsed
            .into_iter()
            .filter(|p| !test_only.iter().any(|t| p.module.starts_with(t)))
            .collect();
        let modules: BTreeSet<ModPath> = parsed.iter().map(|p| p.module.clone()).collect();
        let mut aliases: BTreeMap<(ModPath, String), ModPath> = BTreeMap::new();
        for p in &parsed {
            for (alias, path) in &p.reexports {
                if let Some(abs) = absolute(&modules, &p.module, path) {
                    aliases.insert((p.module.clone(), alias.clone()), abs);
                }
            }
        }
        let mut graph = Graph::default();
        for p in &parsed {
            for (path, line) in &p.refs {
                let Some(abs) = absolute(&modules, &p.module, path) else {
                    continue;
                };
                let target = target_module(&modules, &aliases, abs);
                let seen = Seen {
                    file: p.file.clone(),
                    line: *line,
                    path: path.join("::"),
                };
                graph.add(&p.module, &target, seen);
            }
        }
        graph
    }

    /// The edge between the children of the deepest common parent of `from` and `to`, if
    /// neither contains the other.
    fn add(&mut self, from: &[String], to: &[String], seen: Seen) {
        let k = from.iter().zip(to).take_while(|(a, b)| a == b).count();
        if let (Some(a), Some(b)) = (from.get(k), to.get(k)) {
            self.layers
                .entry(from[..k].to_vec())
                .or_default()
                .entry((a.clone(), b.clone()))
                .or_insert(seen);
        }
    }

    /// Every strongly connected component of more than one module, layer by layer.
    fn cycles(&self) -> Vec<Cycle> {
        let mut out = Vec::new();
        for (parent, edges) in &self.layers {
            for members in strongly_connected(edges.keys()) {
                if members.len() > 1 {
                    out.push(Cycle {
                        parent: parent.clone(),
                        members,
                    });
                }
            }
        }
        out
    }

    /// One cycle through the component, and where each of its edges was seen.
    fn explain(&self, crate_name: &str, cycle: &Cycle) -> String {
        let edges = &self.layers[&cycle.parent];
        let path = simple_cycle(edges.keys(), &cycle.members);
        let mut s = format!(
            "{crate_name}, under {}: {} -> {}\n",
            module_name(&cycle.parent),
            path.join(" -> "),
            path[0]
        );
        for (i, from) in path.iter().enumerate() {
            let to = &path[(i + 1) % path.len()];
            let seen = &edges[&(from.clone(), to.clone())];
            let _ = writeln!(
                s,
                "    {from} -> {to}: {}:{} ({})",
                seen.file, seen.line, seen.path
            );
        }
        s
    }

    /// Every layer's edges, for the record.
    fn describe(&self, crate_name: &str) -> String {
        let mut s = String::new();
        for (parent, edges) in &self.layers {
            let _ = writeln!(s, "{crate_name}, under {}:", module_name(parent));
            let mut from_to: BTreeMap<&str, Vec<&str>> = BTreeMap::new();
            for (a, b) in edges.keys() {
                from_to.entry(a).or_default().push(b);
            }
            for (a, bs) in from_to {
                let _ = writeln!(s, "    {a} -> {}", bs.join(", "));
            }
        }
        s
    }
}

/// `path` as written in `module`, made absolute (without `crate`); `None` when it leaves the
/// crate (`std::..`, `lumberjack_core::..`) or climbs above the root.
fn absolute(modules: &BTreeSet<ModPath>, module: &[String], path: &[String]) -> Option<ModPath> {
    let (first, _) = path.split_first()?;
    let mut abs: ModPath = match first.as_str() {
        "crate" | "$crate" => Vec::new(),
        "super" | "self" => module.to_vec(),
        bare => {
            let mut child = module.to_vec();
            child.push(bare.to_owned());
            if !modules.contains(&child) {
                return None;
            }
            module.to_vec()
        }
    };
    let skip = usize::from(matches!(first.as_str(), "crate" | "$crate" | "self"));
    for seg in &path[skip..] {
        match seg.as_str() {
            "super" => {
                abs.pop()?;
            }
            "self" => {}
            s => abs.push(s.to_owned()),
        }
    }
    Some(abs)
}

/// The module that defines what `abs` names: its longest known prefix, through re-exports.
fn target_module(
    modules: &BTreeSet<ModPath>,
    aliases: &BTreeMap<(ModPath, String), ModPath>,
    mut abs: ModPath,
) -> ModPath {
    // A bound, not a loop guard that matters: re-export chains here are one or two long.
    for _ in 0..16 {
        let k = (0..=abs.len())
            .rev()
            .find(|&k| modules.contains(&abs[..k]))
            .unwrap_or(0);
        let Some(next) = abs.get(k) else {
            return abs;
        };
        match aliases.get(&(abs[..k].to_vec(), next.clone())) {
            Some(target) => {
                let mut through = target.clone();
                through.extend_from_slice(&abs[k + 1..]);
                abs = through;
            }
            None => return abs[..k].to_vec(),
        }
    }
    abs
}

/// Tarjan's algorithm; components with their members sorted, in a fixed order.
fn strongly_connected<'a>(edges: impl Iterator<Item = &'a (String, String)>) -> Vec<Vec<String>> {
    let mut next: BTreeMap<&str, Vec<&str>> = BTreeMap::new();
    for (a, b) in edges {
        next.entry(a).or_default().push(b);
        next.entry(b).or_default();
    }
    struct Walk<'g> {
        next: &'g BTreeMap<&'g str, Vec<&'g str>>,
        index: BTreeMap<&'g str, (usize, usize)>,
        stack: Vec<&'g str>,
        out: Vec<Vec<String>>,
    }
    fn visit<'g>(w: &mut Walk<'g>, v: &'g str) {
        let i = w.index.len();
        w.index.insert(v, (i, i));
        w.stack.push(v);
        for &u in &w.next[v] {
            if !w.index.contains_key(u) {
                visit(w, u);
                let low_u = w.index[u].1;
                let e = w.index.get_mut(v).expect("visited");
                e.1 = e.1.min(low_u);
            } else if w.stack.contains(&u) {
                let idx_u = w.index[u].0;
                let e = w.index.get_mut(v).expect("visited");
                e.1 = e.1.min(idx_u);
            }
        }
        let (idx, low) = w.index[v];
        if idx == low {
            let at = w.stack.iter().rposition(|&x| x == v).expect("on stack");
            let mut comp: Vec<String> = w.stack.drain(at..).map(str::to_owned).collect();
            comp.sort();
            w.out.push(comp);
        }
    }
    let mut w = Walk {
        next: &next,
        index: BTreeMap::new(),
        stack: Vec::new(),
        out: Vec::new(),
    };
    for &v in next.keys() {
        if !w.index.contains_key(v) {
            visit(&mut w, v);
        }
    }
    w.out.sort();
    w.out
}

/// A shortest cycle through the first member, inside the component (breadth first).
fn simple_cycle<'a>(
    edges: impl Iterator<Item = &'a (String, String)>,
    members: &[String],
) -> Vec<String> {
    let inside: Vec<&(String, String)> = edges
        .filter(|(a, b)| members.contains(a) && members.contains(b))
        .collect();
    let start = &members[0];
    let mut came_from: BTreeMap<&String, &String> = BTreeMap::new();
    let mut frontier = vec![start];
    while !frontier.is_empty() {
        let mut next = Vec::new();
        for v in frontier {
            for (_, b) in inside.iter().filter(|(a, _)| a == v) {
                if b == start {
                    let mut path = vec![v.clone()];
                    let mut at = v;
                    while at != start {
                        at = came_from[at];
                        path.push(at.clone());
                    }
                    path.reverse();
                    return path;
                }
                if !came_from.contains_key(b) {
                    came_from.insert(b, v);
                    next.push(b);
                }
            }
        }
        frontier = next;
    }
    unreachable!("a strongly connected component has a cycle through each member")
}

// ------------------------------------------------------------------------------ the parsing

#[derive(Debug, Clone, PartialEq)]
struct Tok {
    text: String,
    line: usize,
}

fn parse_file(file: String, module: ModPath, text: &str) -> Parsed {
    let toks = tokens(&blank_comments_and_literals(text));
    let mut parsed = Parsed {
        file,
        module,
        refs: Vec::new(),
        reexports: Vec::new(),
        test_modules: Vec::new(),
    };
    if starts_with(&toks, 0, &["#", "!", "[", "cfg", "(", "test", ")", "]"]) {
        return parsed;
    }
    let mut i = 0;
    while i < toks.len() {
        let t = toks[i].text.as_str();
        if starts_with(&toks, i, &["#", "[", "cfg", "(", "test", ")", "]"]) {
            let item = after_visibility(&toks, i + 7);
            if text_at(&toks, item) == "mod" && text_at(&toks, item + 2) == ";" {
                parsed
                    .test_modules
                    .push(text_at(&toks, item + 1).to_owned());
            }
            i = skip_item(&toks, i + 7);
        } else if t == "use" {
            let public = i > 0 && (text_at(&toks, i - 1) == "pub" || text_at(&toks, i - 1) == ")");
            let line = toks[i].line;
            let mut leaves = Vec::new();
            i += 1;
            if text_at(&toks, i) == "::" {
                i += 1;
            }
            use_tree(&toks, &mut i, &[], &mut leaves);
            for (path, alias) in leaves {
                if public {
                    if let Some(alias) = alias {
                        parsed.reexports.push((alias, path.clone()));
                    }
                }
                parsed.refs.push((path, line));
            }
        } else if matches!(t, "crate" | "super" | "$crate" | "lumberjack_core")
            && text_at(&toks, i + 1) == "::"
            && !matches!(text_at(&toks, i.wrapping_sub(1)), "::" | "in")
        {
            let line = toks[i].line;
            let mut path = vec![t.to_owned()];
            i += 1;
            while text_at(&toks, i) == "::" && is_ident(text_at(&toks, i + 1)) {
                path.push(text_at(&toks, i + 1).to_owned());
                i += 2;
            }
            parsed.refs.push((path, line));
        } else {
            i += 1;
        }
    }
    parsed
}

/// The leaves of a use tree from `toks[*i]`, each with the name it binds (`None` for a glob).
fn use_tree(
    toks: &[Tok],
    i: &mut usize,
    prefix: &[String],
    out: &mut Vec<(Vec<String>, Option<String>)>,
) {
    let mut path = prefix.to_vec();
    loop {
        match text_at(toks, *i) {
            "{" => {
                *i += 1;
                while !matches!(text_at(toks, *i), "}" | "") {
                    use_tree(toks, i, &path, out);
                    if text_at(toks, *i) == "," {
                        *i += 1;
                    }
                }
                *i += 1;
                return;
            }
            "*" => {
                *i += 1;
                out.push((path, None));
                return;
            }
            id if is_ident(id) => {
                path.push(id.to_owned());
                *i += 1;
                if text_at(toks, *i) == "::" {
                    *i += 1;
                    continue;
                }
                let mut name = if id == "self" {
                    path.pop();
                    path.last().cloned()
                } else {
                    Some(id.to_owned())
                };
                if text_at(toks, *i) == "as" {
                    name = Some(text_at(toks, *i + 1).to_owned());
                    *i += 2;
                }
                out.push((path, name));
                return;
            }
            _ => return,
        }
    }
}

/// Past the item that starts at `i`: at its `;`, or at the end of its first `{..}` block.
fn skip_item(toks: &[Tok], mut i: usize) -> usize {
    let mut depth = 0usize;
    while i < toks.len() {
        match toks[i].text.as_str() {
            "(" | "[" => depth += 1,
            ")" | "]" => depth = depth.saturating_sub(1),
            ";" if depth == 0 => return i + 1,
            "{" if depth == 0 => {
                let mut braces = 0usize;
                while i < toks.len() {
                    match toks[i].text.as_str() {
                        "{" => braces += 1,
                        "}" => {
                            braces -= 1;
                            if braces == 0 {
                                return i + 1;
                            }
                        }
                        _ => {}
                    }
                    i += 1;
                }
            }
            _ => {}
        }
        i += 1;
    }
    i
}

/// Past `pub`, `pub(crate)`, `pub(in path)` at `i`, if there.
fn after_visibility(toks: &[Tok], mut i: usize) -> usize {
    if text_at(toks, i) == "pub" {
        i += 1;
        if text_at(toks, i) == "(" {
            while !matches!(text_at(toks, i), ")" | "") {
                i += 1;
            }
            i += 1;
        }
    }
    i
}

fn text_at(toks: &[Tok], i: usize) -> &str {
    toks.get(i).map_or("", |t| t.text.as_str())
}

fn starts_with(toks: &[Tok], i: usize, want: &[&str]) -> bool {
    want.iter()
        .enumerate()
        .all(|(k, w)| text_at(toks, i + k) == *w)
}

fn is_ident(s: &str) -> bool {
    let mut c = s.chars();
    c.next()
        .is_some_and(|f| f.is_alphabetic() || f == '_' || f == '$')
        && c.all(|x| x.is_alphanumeric() || x == '_')
}

/// Identifiers (with a leading `$` for `$crate`; `r#` dropped), `::`, and single characters.
fn tokens(src: &str) -> Vec<Tok> {
    let c: Vec<char> = src.chars().collect();
    let mut out = Vec::new();
    let (mut i, mut line) = (0, 1);
    while i < c.len() {
        let ch = c[i];
        if ch == '\n' {
            line += 1;
            i += 1;
        } else if ch.is_whitespace() {
            i += 1;
        } else if ch.is_alphanumeric() || ch == '_' || ch == '$' {
            let start = i;
            i += 1;
            while i < c.len() && (c[i].is_alphanumeric() || c[i] == '_') {
                i += 1;
            }
            if c[start..i] == ['r'] && c.get(i) == Some(&'#') {
                // A raw identifier: `r#type` is `type`.
                i += 1;
                let from = i;
                while i < c.len() && (c[i].is_alphanumeric() || c[i] == '_') {
                    i += 1;
                }
                out.push(Tok {
                    text: c[from..i].iter().collect(),
                    line,
                });
                continue;
            }
            out.push(Tok {
                text: c[start..i].iter().collect(),
                line,
            });
        } else if ch == ':' && c.get(i + 1) == Some(&':') {
            out.push(Tok {
                text: "::".into(),
                line,
            });
            i += 2;
        } else {
            out.push(Tok {
                text: ch.to_string(),
                line,
            });
            i += 1;
        }
    }
    out
}

/// `src` with comments, strings and character literals replaced by spaces (newlines kept, so
/// that line numbers stay true). Lifetimes (`'a`) are kept.
fn blank_comments_and_literals(src: &str) -> String {
    let c: Vec<char> = src.chars().collect();
    let mut out = String::with_capacity(src.len());
    let mut i = 0;
    // Blanks `c[from..to]`, keeping its newlines.
    let blank = |out: &mut String, from: usize, to: usize| {
        for &x in &c[from..to.min(c.len())] {
            out.push(if x == '\n' { '\n' } else { ' ' });
        }
    };
    while i < c.len() {
        let end = match (c[i], c.get(i + 1).copied()) {
            ('/', Some('/')) => (i..c.len()).find(|&j| c[j] == '\n').unwrap_or(c.len()),
            ('/', Some('*')) => block_comment_end(&c, i),
            ('r', Some('"' | '#')) if i == 0 || !is_ident_char(c[i - 1]) || byte_prefix(&c, i) => {
                raw_string_end(&c, i).unwrap_or(i)
            }
            ('"', _) => quoted_end(&c, i, '"'),
            ('\'', Some('\\')) => quoted_end(&c, i, '\''),
            ('\'', _) if c.get(i + 2) == Some(&'\'') => i + 3,
            _ => i,
        };
        if end > i {
            blank(&mut out, i, end);
            i = end;
        } else {
            out.push(c[i]);
            i += 1;
        }
    }
    out
}

fn is_ident_char(x: char) -> bool {
    x.is_alphanumeric() || x == '_'
}

/// `br"..."`: the `r` at `i` follows a lone `b`.
fn byte_prefix(c: &[char], i: usize) -> bool {
    i >= 1 && c[i - 1] == 'b' && (i == 1 || !is_ident_char(c[i - 2]))
}

fn block_comment_end(c: &[char], mut i: usize) -> usize {
    let mut depth = 0;
    while i < c.len() {
        match (c[i], c.get(i + 1).copied()) {
            ('/', Some('*')) => {
                depth += 1;
                i += 2;
            }
            ('*', Some('/')) => {
                depth -= 1;
                i += 2;
                if depth == 0 {
                    return i;
                }
            }
            _ => i += 1,
        }
    }
    c.len()
}

/// The end of `r#"..."#` at `i`; `None` when it is a raw identifier (`r#type`).
fn raw_string_end(c: &[char], i: usize) -> Option<usize> {
    let hashes = c[i + 1..].iter().take_while(|&&x| x == '#').count();
    if c.get(i + 1 + hashes) != Some(&'"') {
        return None;
    }
    let mut j = i + 2 + hashes;
    while j < c.len() {
        if c[j] == '"'
            && c[j + 1..]
                .iter()
                .take(hashes)
                .filter(|&&x| x == '#')
                .count()
                == hashes
        {
            return Some(j + 1 + hashes);
        }
        j += 1;
    }
    Some(c.len())
}

/// The end of a string or character literal opened by `quote` at `i`, escapes skipped.
fn quoted_end(c: &[char], i: usize, quote: char) -> usize {
    let mut j = i + 1;
    while j < c.len() {
        match c[j] {
            '\\' => j += 2,
            x if x == quote => return j + 1,
            _ => j += 1,
        }
    }
    c.len()
}
