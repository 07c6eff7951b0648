//! ARCHITECTURE.md's import graph is the code's: every `crate::` module each top-level module
//! imports (outside its tests) is what the table says, and no module uses what the dependency
//! rule keeps from it (tokio, zenoh, prost, files and threads in the pure modules; clap and
//! anyhow outside `cli`).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// The module's source files, tests left out (`tests.rs`, `tests/` folders).
fn files(module: &str) -> Vec<PathBuf> {
    let dir = Path::new(ROOT).join("src").join(module);
    let single = Path::new(ROOT).join("src").join(format!("{module}.rs"));
    let mut out = Vec::new();
    if single.exists() {
        out.push(single);
    }
    let mut stack = vec![dir];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
            if p.is_dir() {
                if name != "tests" {
                    stack.push(p);
                }
            } else if name.ends_with(".rs") && name != "tests.rs" {
                out.push(p);
            }
        }
    }
    out
}

/// The code of a file without comments and without its `#[cfg(test)]` part (which, by the
/// codebase's convention, ends the file).
fn code(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    let mut out = String::new();
    for line in text.lines() {
        let t = line.trim_start();
        if t.starts_with("#[cfg(test)]") {
            break;
        }
        if t.starts_with("//") {
            continue;
        }
        out.push_str(line);
        out.push('\n');
    }
    out
}

fn crate_imports(module: &str) -> BTreeSet<String> {
    let mut set = BTreeSet::new();
    for f in files(module) {
        let c = code(&f);
        let mut rest = c.as_str();
        while let Some(i) = rest.find("crate::") {
            rest = &rest[i + "crate::".len()..];
            let name: String = rest
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                .collect();
            if !name.is_empty() && name != module {
                set.insert(name);
            }
        }
    }
    set
}

fn table() -> BTreeMap<String, BTreeSet<String>> {
    let text = std::fs::read_to_string(Path::new(ROOT).join("ARCHITECTURE.md")).unwrap();
    let start = text.find("<!-- imports:begin -->").expect("imports table");
    let end = text
        .find("<!-- imports:end -->")
        .expect("imports table end");
    let mut out = BTreeMap::new();
    for line in text[start..end].lines() {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        if cells.len() < 3 || !cells[1].starts_with('`') {
            continue;
        }
        let module = cells[1].trim_matches('`').to_string();
        let imports = cells[2]
            .split_whitespace()
            .map(|s| s.trim_matches('`').to_string())
            .collect();
        out.insert(module, imports);
    }
    out
}

#[test]
fn the_documented_import_graph_is_the_codes() {
    let documented = table();
    let lib = std::fs::read_to_string(Path::new(ROOT).join("src/lib.rs")).unwrap();
    let modules: BTreeSet<String> = lib
        .lines()
        .filter_map(|l| l.trim().strip_prefix("pub mod "))
        .map(|m| m.trim_end_matches(';').to_string())
        .collect();
    assert_eq!(
        documented.keys().cloned().collect::<BTreeSet<_>>(),
        modules,
        "ARCHITECTURE.md lists other modules than src/lib.rs"
    );
    let mut wrong = Vec::new();
    for m in &modules {
        let real = crate_imports(m);
        if documented[m] != real {
            wrong.push(format!(
                "{m}: documented {:?}, imports {real:?}",
                documented[m]
            ));
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[test]
fn the_dependency_rule_holds() {
    let pure = [
        "image",
        "num",
        "hdf",
        "geometry",
        "frame",
        "detections",
        "perception",
        "ros2",
        "tracking",
        "pose",
    ];
    let no_network = ["recording", "eval", "synth", "detector", "source"];
    let mut broken = Vec::new();
    // Zenoh is declared in `transport` only: its clients hold its types, never declare.
    for m in ["viz", "dashboard", "daemon", "cli"] {
        for f in files(m) {
            let c = code(&f);
            if c.contains(".declare_") {
                broken.push(format!(
                    "{}: declares on Zenoh outside transport",
                    f.display()
                ));
            }
        }
    }
    let mut check = |m: &str, banned: &[&str]| {
        for f in files(m) {
            let c = code(&f);
            for b in banned {
                if c.contains(b) {
                    broken.push(format!("{}: uses {b}", f.display()));
                }
            }
        }
    };
    for m in pure {
        check(
            m,
            &[
                "tokio",
                "zenoh",
                "prost",
                "std::fs",
                "std::thread",
                "clap",
                "anyhow",
            ],
        );
    }
    for m in no_network {
        check(m, &["tokio", "zenoh", "prost", "clap::", "anyhow"]);
    }
    for m in ["wire", "transport", "daemon", "viz", "dashboard"] {
        check(m, &["clap::", "anyhow"]);
    }
    assert!(broken.is_empty(), "{}", broken.join("\n"));
}
