//! The task of README.md's "Your own task" section, as printed there: `tests/readme/walk.rs`
//! is that code block, and it passes the public environment checker.

use gpstps::core::check::{check_env, EnvCheckOptions, StartKind};

/// README.md's example, verbatim (its `main` is not called here).
#[allow(dead_code)]
mod walk {
    include!("readme/walk.rs");
}

#[test]
fn the_readme_example_is_this_file() {
    let readme = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md"))
        .expect("README.md");
    let start = readme
        .find("A task, and the `main` of your own `stps` that knows it")
        .expect("the section's sentence");
    let block_start = readme[start..]
        .find("```rust,no_run\n")
        .map(|i| start + i + "```rust,no_run\n".len())
        .expect("the code block");
    let block_end = block_start + readme[block_start..].find("```").expect("its end");
    let file = include_str!("readme/walk.rs");
    assert_eq!(
        &readme[block_start..block_end],
        file,
        "README.md's example differs from tests/readme/walk.rs: copy one to the other"
    );
}

#[test]
fn the_readme_task_passes_the_environment_checker() {
    let options = EnvCheckOptions {
        // Every episode starts at 0.
        start: StartKind::Fixed,
        max_ticks: 200,
        ..EnvCheckOptions::default()
    };
    let report = check_env(&walk::WalkSpec { goal: 5.0 }, &options);
    assert!(report.is_ok(), "{report}");
}
