//! The house rules, read from the sources: no import cycle between the modules of a crate, no
//! function a reader cannot hold in their head, no history in comments, docs a reader can
//! skim. Each rule names what breaks it, so a failure says where to look.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use syn::spanned::Spanned;
use syn::visit::Visit;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// Every crate's source folder: the facade's `src/` and each `crates/*/src`.
fn crate_sources() -> Vec<(String, PathBuf)> {
    let root = Path::new(ROOT);
    let mut out = vec![("relief".to_owned(), root.join("src"))];
    let mut crates: Vec<_> = std::fs::read_dir(root.join("crates"))
        .expect("crates/ is readable")
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.join("src").is_dir())
        .collect();
    crates.sort();
    for dir in crates {
        let name = dir
            .file_name()
            .expect("a crate folder has a name")
            .to_string_lossy()
            .into_owned();
        out.push((name, dir.join("src")));
    }
    out
}

fn rust_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d)
            .expect("source folder is readable")
            .flatten()
        {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// The module path a file defines: `lib.rs` → [], `a.rs` and `a/mod.rs` → [a], `a/b.rs` → [a, b].
/// Binaries under `src/bin` are crates of their own and are left out (`None`).
fn module_of(src: &Path, file: &Path) -> Option<Vec<String>> {
    let rel = file.strip_prefix(src).ok()?;
    let mut parts: Vec<String> = rel
        .iter()
        .map(|s| s.to_string_lossy().into_owned())
        .collect();
    if parts.first().is_some_and(|p| p == "bin") {
        return None;
    }
    let last = parts.pop()?;
    let stem = last.trim_end_matches(".rs");
    if !(stem == "mod" || (parts.is_empty() && (stem == "lib" || stem == "main"))) {
        parts.push(stem.to_owned());
    }
    Some(parts)
}

fn parse(file: &Path) -> syn::File {
    let text = std::fs::read_to_string(file).expect("source is readable");
    syn::parse_file(&text).unwrap_or_else(|e| panic!("{} does not parse: {e}", file.display()))
}

fn is_cfg_test(attrs: &[syn::Attribute]) -> bool {
    attrs.iter().any(|a| {
        a.path().is_ident("test")
            || (a.path().is_ident("cfg")
                && a.meta
                    .require_list()
                    .is_ok_and(|l| l.tokens.to_string().contains("test")))
    })
}

/// The crate-relative paths one file refers to, with the line of each.
struct Refs<'a> {
    here: &'a [String],
    children: BTreeSet<String>,
    found: Vec<(Vec<String>, usize)>,
}

impl Refs<'_> {
    fn resolve(&mut self, segs: Vec<String>, line: usize) {
        let Some(first) = segs.first() else { return };
        let abs = match first.as_str() {
            "crate" => segs[1..].to_vec(),
            "self" => self
                .here
                .iter()
                .cloned()
                .chain(segs[1..].iter().cloned())
                .collect(),
            "super" => {
                let mut base = self.here.to_vec();
                let mut rest = &segs[..];
                while rest.first().is_some_and(|s| s == "super") {
                    base.pop();
                    rest = &rest[1..];
                }
                base.into_iter().chain(rest.iter().cloned()).collect()
            }
            name if self.children.contains(name) => self
                .here
                .iter()
                .cloned()
                .chain(segs.iter().cloned())
                .collect(),
            _ => return,
        };
        self.found.push((abs, line));
    }

    fn use_tree(&mut self, prefix: &mut Vec<String>, tree: &syn::UseTree, line: usize) {
        match tree {
            syn::UseTree::Path(p) => {
                prefix.push(p.ident.to_string());
                self.use_tree(prefix, &p.tree, line);
                prefix.pop();
            }
            syn::UseTree::Name(n) => {
                let mut segs = prefix.clone();
                if n.ident != "self" {
                    segs.push(n.ident.to_string());
                }
                self.resolve(segs, line);
            }
            syn::UseTree::Rename(r) => {
                let mut segs = prefix.clone();
                segs.push(r.ident.to_string());
                self.resolve(segs, line);
            }
            syn::UseTree::Glob(_) => self.resolve(prefix.clone(), line),
            syn::UseTree::Group(g) => {
                for t in &g.items {
                    self.use_tree(prefix, t, line);
                }
            }
        }
    }
}

impl<'ast> Visit<'ast> for Refs<'_> {
    fn visit_item_mod(&mut self, m: &'ast syn::ItemMod) {
        // Test modules may reach anywhere; they are not part of the module graph.
        if !is_cfg_test(&m.attrs) {
            syn::visit::visit_item_mod(self, m);
        }
    }
    fn visit_item_use(&mut self, u: &'ast syn::ItemUse) {
        let line = u.span().start().line;
        self.use_tree(&mut Vec::new(), &u.tree, line);
    }
    fn visit_path(&mut self, p: &'ast syn::Path) {
        let segs: Vec<String> = p.segments.iter().map(|s| s.ident.to_string()).collect();
        if segs.len() > 1 {
            self.resolve(segs, p.span().start().line);
        }
        syn::visit::visit_path(self, p);
    }
}

fn child_modules(file: &syn::File) -> BTreeSet<String> {
    file.items
        .iter()
        .filter_map(|i| match i {
            syn::Item::Mod(m) if m.content.is_none() => Some(m.ident.to_string()),
            _ => None,
        })
        .collect()
}

/// One crate's module graph: an edge for every reference from a module to another module that
/// is not its own descendant (a module declaring and re-exporting its children is the tree, not
/// an import), with the first place each edge is made.
fn module_graph(src: &Path) -> BTreeMap<Vec<String>, BTreeMap<Vec<String>, String>> {
    let files: Vec<(Vec<String>, PathBuf)> = rust_files(src)
        .into_iter()
        .filter_map(|f| module_of(src, &f).map(|m| (m, f)))
        .collect();
    let asts: Vec<syn::File> = files.iter().map(|(_, f)| parse(f)).collect();
    // Test modules in files of their own (`#[cfg(test)] mod tests;`) are left out like inline ones.
    let tests: BTreeSet<Vec<String>> = files
        .iter()
        .zip(&asts)
        .flat_map(|((module, _), ast)| {
            ast.items.iter().filter_map(move |i| match i {
                syn::Item::Mod(m) if m.content.is_none() && is_cfg_test(&m.attrs) => Some(
                    module
                        .iter()
                        .cloned()
                        .chain([m.ident.to_string()])
                        .collect(),
                ),
                _ => None,
            })
        })
        .collect();
    let (files, asts): (Vec<_>, Vec<_>) = files
        .into_iter()
        .zip(asts)
        .filter(|((module, _), _)| !tests.iter().any(|t| module.starts_with(t)))
        .unzip();
    let modules: BTreeSet<Vec<String>> = files.iter().map(|(m, _)| m.clone()).collect();
    let mut graph: BTreeMap<Vec<String>, BTreeMap<Vec<String>, String>> = BTreeMap::new();
    for ((module, file), ast) in files.iter().zip(asts) {
        let mut refs = Refs {
            here: module,
            children: child_modules(&ast),
            found: Vec::new(),
        };
        refs.visit_file(&ast);
        let edges = graph.entry(module.clone()).or_default();
        for (path, line) in refs.found {
            // The deepest module the path names.
            let target = (0..=path.len())
                .rev()
                .map(|n| path[..n].to_vec())
                .find(|p| modules.contains(p))
                .unwrap_or_default();
            if target.starts_with(module) {
                continue;
            }
            let rel = file
                .strip_prefix(ROOT)
                .unwrap_or(file)
                .display()
                .to_string();
            edges
                .entry(target)
                .or_insert_with(|| format!("{rel}:{line}"));
        }
    }
    graph
}

fn name(m: &[String]) -> String {
    if m.is_empty() {
        "crate".to_owned()
    } else {
        m.join("::")
    }
}

/// Strongly connected components with more than one module (Tarjan's algorithm).
fn cycles(graph: &BTreeMap<Vec<String>, BTreeMap<Vec<String>, String>>) -> Vec<Vec<Vec<String>>> {
    struct State<'g> {
        graph: &'g BTreeMap<Vec<String>, BTreeMap<Vec<String>, String>>,
        index: BTreeMap<&'g Vec<String>, usize>,
        low: BTreeMap<&'g Vec<String>, usize>,
        stack: Vec<&'g Vec<String>>,
        on_stack: BTreeSet<&'g Vec<String>>,
        out: Vec<Vec<Vec<String>>>,
    }
    fn visit<'g>(s: &mut State<'g>, v: &'g Vec<String>) {
        let i = s.index.len();
        s.index.insert(v, i);
        s.low.insert(v, i);
        s.stack.push(v);
        s.on_stack.insert(v);
        if let Some(edges) = s.graph.get(v) {
            for w in edges.keys() {
                let Some((w, _)) = s.graph.get_key_value(w) else {
                    continue;
                };
                if !s.index.contains_key(w) {
                    visit(s, w);
                    let lw = s.low[w];
                    let lv = s.low[v];
                    s.low.insert(v, lv.min(lw));
                } else if s.on_stack.contains(w) {
                    let iw = s.index[w];
                    let lv = s.low[v];
                    s.low.insert(v, lv.min(iw));
                }
            }
        }
        if s.low[v] == s.index[v] {
            let mut scc = Vec::new();
            while let Some(w) = s.stack.pop() {
                s.on_stack.remove(w);
                scc.push(w.clone());
                if w == v {
                    break;
                }
            }
            if scc.len() > 1 {
                scc.sort();
                s.out.push(scc);
            }
        }
    }
    let mut s = State {
        graph,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on_stack: BTreeSet::new(),
        out: Vec::new(),
    };
    for v in graph.keys() {
        if !s.index.contains_key(v) {
            visit(&mut s, v);
        }
    }
    s.out
}

/// One concrete cycle through `start` inside its component, each step with where it is made.
fn one_cycle(
    graph: &BTreeMap<Vec<String>, BTreeMap<Vec<String>, String>>,
    scc: &[Vec<String>],
) -> String {
    let inside: BTreeSet<&Vec<String>> = scc.iter().collect();
    let start = &scc[0];
    // Breadth-first from start back to start, staying inside the component.
    let mut prev: BTreeMap<&Vec<String>, &Vec<String>> = BTreeMap::new();
    let mut queue = std::collections::VecDeque::from([start]);
    let mut end = None;
    'search: while let Some(v) = queue.pop_front() {
        for w in graph.get(v).into_iter().flat_map(|e| e.keys()) {
            if !inside.contains(w) {
                continue;
            }
            if w == start {
                end = Some(v);
                break 'search;
            }
            if !prev.contains_key(w) {
                prev.insert(w, v);
                queue.push_back(w);
            }
        }
    }
    let mut path = vec![start];
    let mut at = end.expect("a component of two or more modules has a cycle through each");
    while at != start {
        path.push(at);
        at = prev[at];
    }
    path.push(start);
    path.reverse();
    let mut out = String::new();
    for pair in path.windows(2) {
        let at = &graph[pair[0]][pair[1]];
        let _ = write!(out, "\n      {} → {} ({at})", name(pair[0]), name(pair[1]));
    }
    out
}

#[test]
fn no_crate_has_an_import_cycle_between_its_modules() {
    let mut report = String::new();
    for (krate, src) in crate_sources() {
        let graph = module_graph(&src);
        for scc in cycles(&graph) {
            let names: Vec<String> = scc.iter().map(|m| name(m)).collect();
            let _ = write!(
                report,
                "\n  {krate}: {} modules import each other: {}\n    for example:{}",
                scc.len(),
                names.join(", "),
                one_cycle(&graph, &scc)
            );
        }
    }
    assert!(
        report.is_empty(),
        "import cycles (a module may use its descendants and anything that does not lead back to it):{report}"
    );
}

/// Non-test functions and methods, with their first line, length in lines and parameter count.
struct Functions<'a> {
    file: &'a str,
    found: Vec<(String, usize, usize, usize)>,
}

impl Functions<'_> {
    fn record(&mut self, name: &syn::Ident, sig: &syn::Signature, span: proc_macro2::Span) {
        let (start, end) = (span.start().line, span.end().line);
        self.found.push((
            format!("{}:{start} {name}", self.file),
            start,
            end - start + 1,
            sig.inputs.len(),
        ));
    }
}

impl<'ast> Visit<'ast> for Functions<'_> {
    fn visit_item_mod(&mut self, m: &'ast syn::ItemMod) {
        if !is_cfg_test(&m.attrs) {
            syn::visit::visit_item_mod(self, m);
        }
    }
    fn visit_item_fn(&mut self, f: &'ast syn::ItemFn) {
        if !is_cfg_test(&f.attrs) {
            self.record(&f.sig.ident, &f.sig, f.span());
            syn::visit::visit_item_fn(self, f);
        }
    }
    fn visit_impl_item_fn(&mut self, f: &'ast syn::ImplItemFn) {
        if !is_cfg_test(&f.attrs) {
            self.record(&f.sig.ident, &f.sig, f.span());
            syn::visit::visit_impl_item_fn(self, f);
        }
    }
    fn visit_trait_item_fn(&mut self, f: &'ast syn::TraitItemFn) {
        if f.default.is_some() {
            self.record(&f.sig.ident, &f.sig, f.span());
        }
        syn::visit::visit_trait_item_fn(self, f);
    }
}

/// The library and binary sources and the examples: everything but tests.
fn shipped_files() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = crate_sources()
        .into_iter()
        .flat_map(|(_, s)| rust_files(&s))
        .collect();
    files.extend(rust_files(&Path::new(ROOT).join("examples")));
    files
}

const MAX_FUNCTION_LINES: usize = 150;
const MAX_PARAMETERS: usize = 7;

#[test]
fn no_function_is_over_150_lines_or_takes_over_seven_parameters() {
    let mut report = String::new();
    for file in shipped_files() {
        let rel = file
            .strip_prefix(ROOT)
            .unwrap_or(&file)
            .display()
            .to_string();
        let mut f = Functions {
            file: &rel,
            found: Vec::new(),
        };
        f.visit_file(&parse(&file));
        for (at, _, lines, params) in f.found {
            if lines > MAX_FUNCTION_LINES {
                let _ = write!(
                    report,
                    "\n  {at}: {lines} lines (at most {MAX_FUNCTION_LINES})"
                );
            }
            if params > MAX_PARAMETERS {
                let _ = write!(
                    report,
                    "\n  {at}: {params} parameters (at most {MAX_PARAMETERS})"
                );
            }
        }
    }
    assert!(report.is_empty(), "functions to split:{report}");
}

fn lines_of(file: &Path) -> usize {
    std::fs::read_to_string(file)
        .expect("source is readable")
        .lines()
        .count()
}

#[test]
fn the_renderer_has_no_file_over_800_lines_and_the_facade_stays_small() {
    let root = Path::new(ROOT);
    let mut report = String::new();
    for file in rust_files(&root.join("crates/relief-render/src")) {
        let n = lines_of(&file);
        if n > 800 {
            let _ = write!(
                report,
                "\n  {}: {n} lines (at most 800)",
                file.strip_prefix(root).unwrap_or(&file).display()
            );
        }
    }
    let facade: usize = rust_files(&root.join("src"))
        .iter()
        .map(|f| lines_of(f))
        .sum();
    if facade > 2500 {
        let _ = write!(
            report,
            "\n  src/: {facade} lines in all (at most 2 500: measurement belongs in relief-lab)"
        );
    }
    assert!(report.is_empty(), "files too large:{report}");
}

/// Comment text of a source file (Rust `//` comments and doc comments, WGSL `//` comments), with
/// line numbers. String literals are not comments; a `//` inside one is rare enough in this
/// code base that a line holding a quote before the `//` is skipped.
fn comments(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.lines().enumerate().filter_map(|(i, line)| {
        let at = line.find("//")?;
        if line[..at].contains('"') {
            return None;
        }
        Some((i + 1, &line[at..]))
    })
}

/// A word of 7–40 hex digits with at least one digit and one letter: how a commit is named.
fn looks_like_commit(word: &str) -> bool {
    (7..=40).contains(&word.len())
        && word
            .chars()
            .all(|c| c.is_ascii_hexdigit() && !c.is_ascii_uppercase())
        && word.chars().any(|c| c.is_ascii_digit())
        && word.chars().any(|c| c.is_ascii_alphabetic())
}

fn mentions_issue(comment: &str) -> bool {
    let lower = comment.to_lowercase();
    let bytes = lower.as_bytes();
    lower.match_indices("issue").any(|(at, _)| {
        let rest = &lower[at + 5..];
        let rest = rest.trim_start_matches([' ', '#']);
        rest.starts_with(|c: char| c.is_ascii_digit())
            && (at == 0 || !bytes[at - 1].is_ascii_alphabetic())
    }) || lower
        .split(|c: char| !(c.is_ascii_alphanumeric() || c == '#'))
        .any(|w| w.len() > 1 && w.starts_with('#') && w[1..].chars().all(|c| c.is_ascii_digit()))
}

#[test]
fn comments_name_no_issue_numbers_or_commits() {
    let root = Path::new(ROOT);
    let mut files = shipped_files();
    files.retain(|f| f.starts_with(root.join("crates")) || f.starts_with(root.join("src")));
    let mut shaders: Vec<PathBuf> = std::fs::read_dir(root.join("shaders"))
        .expect("shaders/ is readable")
        .flatten()
        .map(|e| e.path())
        .collect();
    shaders.sort();
    files.extend(shaders);
    let mut report = String::new();
    for file in files {
        let text = std::fs::read_to_string(&file).expect("source is readable");
        for (line, comment) in comments(&text) {
            let commit = comment
                .split(|c: char| !c.is_ascii_alphanumeric())
                .find(|w| looks_like_commit(w));
            // A figure from a borrowed machine is a measurement with a date: docs/results/.
            let lent = comment.to_lowercase().contains("the lent ");
            if mentions_issue(comment) || commit.is_some() || lent {
                let rel = file.strip_prefix(root).unwrap_or(&file).display();
                let _ = write!(report, "\n  {rel}:{line}: {}", comment.trim());
            }
        }
    }
    assert!(
        report.is_empty(),
        "comments say why, not when (history lives in git log, measurements in docs/results/):{report}"
    );
}

/// Prose paragraphs of a Markdown file: runs of non-blank lines outside code fences and tables,
/// a list item starting a paragraph of its own.
fn paragraphs(text: &str) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut fenced = false;
    let mut current: Option<(usize, usize)> = None;
    for (i, line) in text.lines().enumerate() {
        let t = line.trim_start();
        if t.starts_with("```") {
            fenced = !fenced;
        }
        let item = t.starts_with("- ")
            || t.starts_with("* ")
            || t.split_once(". ")
                .is_some_and(|(n, _)| !n.is_empty() && n.chars().all(|c| c.is_ascii_digit()));
        let prose = !fenced
            && !t.is_empty()
            && !t.starts_with('|')
            && !t.starts_with('#')
            && !t.starts_with("```");
        if !prose || item {
            out.extend(current.take());
        }
        if prose {
            // A list item's marker is not a word.
            let words = t.split_whitespace().count() - usize::from(item);
            current = Some(match current {
                Some((start, n)) => (start, n + words),
                None => (i + 1, words),
            });
        }
    }
    out.extend(current);
    out
}

#[test]
fn readme_and_architecture_read_as_a_guide() {
    let root = Path::new(ROOT);
    let mut report = String::new();
    let readme = std::fs::read_to_string(root.join("README.md")).expect("README.md is readable");
    let n = readme.lines().count();
    if n > 160 {
        let _ = write!(report, "\n  README.md: {n} lines (at most 160)");
    }
    for doc in ["README.md", "ARCHITECTURE.md"] {
        let text = std::fs::read_to_string(root.join(doc)).expect("doc is readable");
        for (line, words) in paragraphs(&text) {
            if words > 120 {
                let _ = write!(
                    report,
                    "\n  {doc}:{line}: a paragraph of {words} words (at most 120)"
                );
            }
        }
    }
    assert!(report.is_empty(), "docs to shorten:{report}");
}

#[test]
fn the_house_checks_find_what_they_look_for() {
    // Each rule's detector, on text that breaks it and text that does not.
    assert!(mentions_issue("// fixed in issue 12"));
    assert!(mentions_issue("// see #23"));
    assert!(!mentions_issue("// the issue is the bracket"));
    assert!(looks_like_commit("b761430"));
    assert!(!looks_like_commit("deadbeef") && !looks_like_commit("1234567"));
    assert_eq!(
        paragraphs("a b\nc\n\n- d e\n- f\n| g h |\n```\ni j k\n```\nl"),
        vec![(1, 3), (4, 2), (5, 1), (10, 1)]
    );
    let mut graph = BTreeMap::new();
    let (a, b, c) = (
        vec!["a".to_owned()],
        vec!["b".to_owned()],
        vec!["c".to_owned()],
    );
    graph.insert(a.clone(), BTreeMap::from([(b.clone(), "x:1".to_owned())]));
    graph.insert(b.clone(), BTreeMap::from([(a.clone(), "y:2".to_owned())]));
    graph.insert(c.clone(), BTreeMap::from([(a.clone(), "z:3".to_owned())]));
    let found = cycles(&graph);
    assert_eq!(found, vec![vec![a.clone(), b.clone()]]);
    assert!(one_cycle(&graph, &found[0]).contains("a → b (x:1)"));
}

/// The relative link targets of a Markdown text: `](target)` outside code fences, without an
/// `#anchor`, leaving out web addresses and links within the page.
fn relative_links(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    let mut fenced = false;
    for (i, line) in text.lines().enumerate() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
        }
        if fenced {
            continue;
        }
        for (at, _) in line.match_indices("](") {
            let rest = &line[at + 2..];
            let Some(end) = rest.find(')') else { continue };
            let target = rest[..end].split('#').next().unwrap_or_default();
            if !target.is_empty() && !target.contains("://") && !target.starts_with("mailto:") {
                out.push((i + 1, target.to_owned()));
            }
        }
    }
    out
}

#[test]
fn every_relative_link_in_the_docs_points_at_a_file() {
    let root = Path::new(ROOT);
    let mut docs = vec![root.join("README.md"), root.join("ARCHITECTURE.md")];
    let mut stack = vec![root.join("docs")];
    while let Some(dir) = stack.pop() {
        for e in std::fs::read_dir(&dir)
            .expect("docs/ is readable")
            .flatten()
        {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "md") {
                docs.push(p);
            }
        }
    }
    docs.sort();
    let mut report = String::new();
    for doc in docs {
        let text = std::fs::read_to_string(&doc).expect("doc is readable");
        let dir = doc.parent().expect("a doc has a folder");
        for (line, target) in relative_links(&text) {
            if !dir.join(&target).exists() {
                let rel = doc.strip_prefix(root).unwrap_or(&doc).display();
                let _ = write!(report, "\n  {rel}:{line}: {target}");
            }
        }
    }
    assert!(
        report.is_empty(),
        "links to files that do not exist:{report}"
    );
}
