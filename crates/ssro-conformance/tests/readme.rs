//! The README's Rust examples are the crates' doctests: each ```` ```rust ```` block of
//! `README.md` stands, line for line, as what rustdoc shows of a doctest in the crate
//! docs of `ssro-cpu` or `ssro-gpu` (their hidden lines make the values the README takes
//! as given). `cargo test` compiles those doctests, and runs the CPU one, so the README's
//! code cannot drift from the API unseen.

use std::path::Path;

fn read(relative: &str) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(relative);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The fenced code blocks among `lines`: each fence's info string and the lines inside.
fn fenced<'a>(lines: impl IntoIterator<Item = &'a str>) -> Vec<(String, Vec<&'a str>)> {
    let mut blocks = Vec::new();
    let mut open: Option<(String, Vec<&str>)> = None;
    for line in lines {
        let fence = line.trim_start().strip_prefix("```");
        match (&mut open, fence) {
            (None, Some(info)) => open = Some((info.trim().to_owned(), Vec::new())),
            (Some(_), Some(_)) => blocks.extend(open.take()),
            (Some((_, body)), None) => body.push(line),
            (None, None) => {}
        }
    }
    assert!(open.is_none(), "a code block is not closed");
    blocks
}

/// A crate's `//!` docs, each line without its marker and the one space after it.
fn crate_docs(source: &str) -> Vec<&str> {
    source
        .lines()
        .filter_map(|l| l.strip_prefix("//!"))
        .map(|l| l.strip_prefix(' ').unwrap_or(l))
        .collect()
}

/// What rustdoc shows of a doctest: its lines but the hidden ones (`# ...` or `#`).
fn shown<'a>(body: &[&'a str]) -> Vec<&'a str> {
    body.iter()
        .copied()
        .filter(|l| {
            let t = l.trim_start();
            t != "#" && !t.starts_with("# ")
        })
        .collect()
}

/// Rust doctests: fences with no info string, or Rust's (`rust`, `no_run` and the like),
/// not another language's.
fn is_doctest(info: &str) -> bool {
    info.split(',').all(|w| {
        matches!(
            w.trim(),
            "" | "rust" | "no_run" | "should_panic" | "compile_fail" | "edition2021"
        )
    })
}

#[test]
fn every_rust_example_of_the_readme_is_a_doctest_of_a_crate() {
    let readme = read("../../README.md");
    let examples: Vec<Vec<&str>> = fenced(readme.lines())
        .into_iter()
        .filter(|(info, _)| info == "rust")
        .map(|(_, body)| body)
        .collect();
    // The README has had two (the GPU pass in your renderer, the CPU pass as a library):
    // none found would make this test pass on nothing.
    assert!(
        examples.len() >= 2,
        "the README's Rust examples were not found ({} found)",
        examples.len()
    );
    let sources = [
        ("crates/ssro-cpu/src/lib.rs", read("../ssro-cpu/src/lib.rs")),
        ("crates/ssro-gpu/src/lib.rs", read("../ssro-gpu/src/lib.rs")),
    ];
    let doctests: Vec<(&str, Vec<&str>)> = sources
        .iter()
        .flat_map(|(name, source)| {
            fenced(crate_docs(source))
                .into_iter()
                .filter(|(info, _)| is_doctest(info))
                .map(move |(_, body)| (*name, shown(&body)))
        })
        .collect();
    for example in &examples {
        if doctests.iter().any(|(_, d)| d == example) {
            continue;
        }
        // Name the doctest that shares the example's first line, and where they part.
        let near = doctests.iter().find(|(_, d)| d.first() == example.first());
        let detail = match near {
            Some((name, d)) => {
                let at = example.iter().zip(d).position(|(a, b)| a != b);
                let at = at.unwrap_or(example.len().min(d.len()));
                format!(
                    "{name}'s doctest with the same first line parts from it at line {}: README {:?}, doctest {:?}",
                    at + 1,
                    example.get(at),
                    d.get(at)
                )
            }
            None => "no doctest starts with its first line".to_owned(),
        };
        panic!(
            "README.md's example beginning {:?} is no crate's doctest: {detail}. Change both.",
            example.first()
        );
    }
}

/// Every path that the README names from the repository's root (a code span that starts
/// with one of its top-level folders) exists.
#[test]
fn every_path_the_readme_names_exists() {
    let readme = read("../../README.md");
    // The prose alone: a fence's three backticks would pair code spans wrongly.
    let mut in_block = false;
    let prose: Vec<&str> = readme
        .lines()
        .filter(|l| {
            let fence = l.trim_start().starts_with("```");
            in_block ^= fence;
            !fence && !in_block
        })
        .collect();
    let prose = prose.join("\n");
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let tops = [
        "crates/",
        "shaders/",
        "xtask/",
        "testdata/",
        ".ci/",
        ".cargo/",
    ];
    let paths: Vec<&str> = prose
        .split('`')
        .skip(1)
        .step_by(2)
        .filter(|span| tops.iter().any(|t| span.starts_with(t)))
        .collect();
    // The README names a dozen or more (the crates, their tests and examples, the CI
    // script): none found would pass on nothing.
    assert!(paths.len() >= 10, "found {paths:?}");
    let missing: Vec<&&str> = paths.iter().filter(|p| !root.join(p).exists()).collect();
    assert!(
        missing.is_empty(),
        "README.md names paths that do not exist: {missing:?}"
    );
}
