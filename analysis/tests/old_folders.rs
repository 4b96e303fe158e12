//! Results folders written before manifest format 2 still read: `tests/fixtures/format1-crane`
//! is a real format-1 folder (see `tests/fixtures/README.md`).

use gpstps_analysis::tradeoff::{tradeoff_points, CostFolder};
use gpstps_analysis::{plot_dir, report_dir, FigureOptions};
use std::path::{Path, PathBuf};

/// A copy of the fixture in a temporary folder (figures and reports are written into it).
fn fixture_copy() -> (tempfile::TempDir, PathBuf) {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/format1-crane");
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("format1-crane");
    std::fs::create_dir_all(&dir).unwrap();
    for entry in std::fs::read_dir(&src).unwrap() {
        let path = entry.unwrap().path();
        std::fs::copy(&path, dir.join(path.file_name().unwrap())).unwrap();
    }
    (tmp, dir)
}

#[test]
fn a_format_1_folder_plots_and_reports() {
    let (_keep, dir) = fixture_copy();
    let files = plot_dir(&dir, &FigureOptions::default()).unwrap();
    let names: Vec<String> = files
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    for expected in [
        "curves-fixed-duration.png",
        "decisions-fixed-duration.svg",
        "action-policy.png",
        "duration-policy.svg",
    ] {
        assert!(
            names.iter().any(|n| n == expected),
            "{expected} in {names:?}"
        );
    }
    let report =
        std::fs::read_to_string(report_dir(&dir, &FigureOptions::default()).unwrap()).unwrap();
    for row in ["| **gpstps** |", "| gpps-d1 |", "| gpps-d3 |"] {
        assert!(report.contains(row), "{row}: {report}");
    }
    // The task comes from the format-1 manifest.
    assert!(
        report.contains("2 discrete actions (grasp, scatter)"),
        "{report}"
    );
    assert!(report.contains("P(scatter)"), "{report}");
}

#[test]
fn a_format_1_folder_gives_its_fixed_durations_to_the_tradeoff() {
    let (_keep, dir) = fixture_copy();
    let points = tradeoff_points(&[CostFolder { cost: 0.0, dir }]).unwrap();
    let fixed: Vec<(&str, Option<u32>)> = points
        .iter()
        .map(|p| (p.method.as_str(), p.fixed_duration()))
        .collect();
    assert_eq!(
        fixed,
        vec![("gpstps", None), ("gpps-d1", Some(1)), ("gpps-d3", Some(3))]
    );
}
