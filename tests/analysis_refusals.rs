//! `stps plot` and `stps report` refuse numbers they cannot trust and never leave half a
//! figure: a NaN in a results file is an error naming the file, row and column; a
//! `curves.csv` without rows is an error naming it; a figure whose write fails (a full disk)
//! leaves the previous figure as it was.

mod common;

use common::{fails, stps, succeeds, temp_dir_in};
use std::path::{Path, PathBuf};
use std::process::Command;

/// A copy of the format-1 fixture folder (a crane run of two seeds) named `name`.
fn results_folder(name: &str) -> PathBuf {
    let fixture =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("analysis/tests/fixtures/format1-crane");
    let dir = temp_dir_in("analysis-refusals", name).join("crane");
    std::fs::create_dir_all(&dir).unwrap();
    for entry in std::fs::read_dir(&fixture).unwrap() {
        let entry = entry.unwrap();
        std::fs::copy(entry.path(), dir.join(entry.file_name())).unwrap();
    }
    dir
}

/// Replace the `column`-th cell of the `row`-th data row (from 1) of the CSV file `path`.
fn set_cell(path: &Path, row: usize, column: usize, value: &str) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let mut cells: Vec<&str> = lines[row].split(',').collect();
    cells[column] = value;
    lines[row] = cells.join(",");
    std::fs::write(path, lines.join("\n") + "\n").unwrap();
}

#[test]
fn a_nan_in_eval_csv_is_an_error_naming_file_row_and_column() {
    let dir = results_folder("nan");
    let eval = dir.join("eval.csv");
    let header = std::fs::read_to_string(&eval).unwrap();
    let column = header
        .lines()
        .next()
        .unwrap()
        .split(',')
        .position(|c| c == "mean_return")
        .unwrap();
    set_cell(&eval, 3, column, "NaN");
    let err = fails(stps().arg("report").arg(&dir));
    for needle in ["eval.csv", "row 3", "mean_return", "NaN"] {
        assert!(err.contains(needle), "{err} lacks {needle}");
    }
    assert!(
        !dir.join("report.md").exists(),
        "no report is written from it"
    );
    set_cell(&eval, 3, column, "inf");
    let err = fails(stps().arg("plot").arg(&dir));
    assert!(err.contains("eval.csv") && err.contains("inf"), "{err}");
}

#[test]
fn a_curves_csv_without_rows_is_an_error_naming_it() {
    let dir = results_folder("empty-curves");
    let curves = dir.join("curves.csv");
    let header = std::fs::read_to_string(&curves)
        .unwrap()
        .lines()
        .next()
        .unwrap()
        .to_string();
    for text in [format!("{header}\n"), String::new()] {
        std::fs::write(&curves, &text).unwrap();
        let err = fails(stps().arg("plot").arg(&dir));
        assert!(
            err.contains("curves.csv") && err.contains("no rows"),
            "{text:?}: {err}"
        );
        assert!(
            !dir.join("figures").exists()
                || std::fs::read_dir(dir.join("figures"))
                    .unwrap()
                    .next()
                    .is_none(),
            "nothing is drawn from it"
        );
        let err = fails(stps().arg("report").arg(&dir));
        assert!(err.contains("curves.csv"), "{err}");
    }
}

/// `stps ARGS...` with its files limited to `blocks` blocks of 512 bytes, as on a disk that
/// fills up: a write beyond fails (with the signal it would raise ignored).
fn with_small_files(blocks: u32, args: &[&Path]) -> Command {
    let mut cmd = Command::new("sh");
    cmd.arg("-c")
        .arg(format!(
            "ulimit -f {blocks} && trap '' XFSZ && exec \"$0\" \"$@\""
        ))
        .arg(env!("CARGO_BIN_EXE_stps"))
        .args(args);
    cmd
}

/// Every file of `dir` and its bytes, by name.
fn contents(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    files.sort();
    files
}

#[test]
fn a_figure_that_cannot_be_written_leaves_the_previous_one() {
    let dir = results_folder("full-disk");
    succeeds(stps().arg("plot").arg(&dir));
    let figures = dir.join("figures");
    let before = contents(&figures);
    assert!(before
        .iter()
        .any(|(name, _)| name == "curves-fixed-duration.png"));
    // Different figures, so that a half-written one would show: a title of another name.
    let summary = dir.join("summary.json");
    let text = std::fs::read_to_string(&summary).unwrap();
    std::fs::write(&summary, text.replace("format1-crane", "renamed")).unwrap();
    let err = fails(&mut with_small_files(4, &[Path::new("plot"), &dir]));
    assert!(err.contains("figures"), "the error names the figure: {err}");
    assert_eq!(
        contents(&figures),
        before,
        "every figure is the previous one, whole, and no temporary file is left"
    );
    let err = fails(&mut with_small_files(4, &[Path::new("report"), &dir]));
    assert!(!err.is_empty());
    assert!(!dir.join("report.md").exists(), "no partial report");
    assert_eq!(contents(&figures), before);
}
