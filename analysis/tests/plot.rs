//! Figures: files are written, non-empty, PNG and SVG.

mod common;

use gpstps_analysis::{plot_dir, FigureOptions, MethodGroup};
use std::path::{Path, PathBuf};

fn names(files: &[PathBuf]) -> Vec<String> {
    files
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect()
}

fn check_files(files: &[PathBuf]) {
    for f in files {
        let bytes = std::fs::read(f).unwrap();
        assert!(
            bytes.len() > 1000,
            "{} is {} bytes",
            f.display(),
            bytes.len()
        );
        match f.extension().and_then(|e| e.to_str()) {
            Some("png") => assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{}", f.display()),
            Some("svg") => {
                let text = String::from_utf8(bytes).unwrap();
                assert!(text.contains("<svg") && text.contains("</svg>"));
                assert!(text.contains("<text"), "{} has no text", f.display());
            }
            other => panic!("unexpected extension {other:?}"),
        }
    }
}

#[test]
fn paper_study_figures() {
    let (_keep, root) = common::figure_root();
    let dir = root.join("setting1");
    common::write_synthetic(&dir, &common::paper_methods(), 10, 30, 1.2);
    let files = plot_dir(&dir, &FigureOptions::default()).unwrap();
    assert_eq!(
        names(&files),
        vec![
            "curves-fixed-duration.png",
            "curves-fixed-duration.svg",
            "curves-nn.png",
            "curves-nn.svg",
            "decisions-fixed-duration.png",
            "decisions-fixed-duration.svg",
            "decisions-nn.png",
            "decisions-nn.svg",
            "action-policy.png",
            "action-policy.svg",
            "duration-policy.png",
            "duration-policy.svg",
        ]
    );
    assert!(files.iter().all(|f| f.starts_with(dir.join("figures"))));
    check_files(&files);
    let svg = std::fs::read_to_string(dir.join("figures/curves-nn.svg")).unwrap();
    assert!(svg.contains("nn-stps-h100") && svg.contains("gpstps") && svg.contains("episodes"));
    let svg = std::fs::read_to_string(dir.join("figures/decisions-nn.svg")).unwrap();
    assert!(svg.contains("decisions per episode"), "{svg}");
    // No manifest: the action axis is the neutral `P(action 1)`.
    let svg = std::fs::read_to_string(dir.join("figures/action-policy.svg")).unwrap();
    assert!(svg.contains("P(action 1)"), "{svg}");
}

fn write_other(dir: &Path) {
    let methods = [("ppo", 1.0), ("random", 0.1), ("gpps-d2", 0.3)];
    common::write_synthetic(dir, &methods, 4, 8, 2.0);
}

#[test]
fn other_experiments_plot_sensibly() {
    let (_keep, root) = common::figure_root();
    let dir = root.join("other");
    write_other(&dir);
    // No reference method here: the fixed-duration group and the other methods get a figure
    // each, the empty NN group none, and no policy figure (they are of the reference).
    let files = plot_dir(&dir, &FigureOptions::default()).unwrap();
    assert_eq!(
        names(&files),
        vec![
            "curves-fixed-duration.png",
            "curves-fixed-duration.svg",
            "curves-all.png",
            "curves-all.svg",
            "decisions-fixed-duration.png",
            "decisions-fixed-duration.svg",
            "decisions-all.png",
            "decisions-all.svg",
        ]
    );
    check_files(&files);
    // With `ppo` as the reference and a custom group.
    let opts = FigureOptions {
        reference: "ppo".into(),
        groups: vec![MethodGroup::new("Baselines!", "ra")],
        figures_subdir: "figs".into(),
        ..FigureOptions::default()
    };
    let files = plot_dir(&dir, &opts).unwrap();
    assert_eq!(
        names(&files),
        vec![
            "curves-baselines.png",
            "curves-baselines.svg",
            "curves-all.png",
            "curves-all.svg",
            "decisions-baselines.png",
            "decisions-baselines.svg",
            "decisions-all.png",
            "decisions-all.svg",
            "action-policy.png",
            "action-policy.svg",
            "duration-policy.png",
            "duration-policy.svg",
        ]
    );
    check_files(&files);
}

#[test]
fn single_method_and_missing_files() {
    let (_keep, root) = common::figure_root();
    let dir = root.join("one");
    common::write_synthetic(&dir, &[("gpstps", 1.0)], 1, 3, 1.0);
    std::fs::remove_file(dir.join("policy.csv")).unwrap();
    let files = plot_dir(&dir, &FigureOptions::default()).unwrap();
    std::fs::copy(
        dir.join("figures/curves-all.png"),
        root.join("one-curves-all.png"),
    )
    .unwrap();
    assert_eq!(
        names(&files),
        vec![
            "curves-all.png",
            "curves-all.svg",
            "decisions-all.png",
            "decisions-all.svg"
        ]
    );
    check_files(&files);
    std::fs::remove_file(dir.join("curves.csv")).unwrap();
    let err = plot_dir(&dir, &FigureOptions::default()).unwrap_err();
    assert!(err.to_string().contains("curves.csv"), "{err}");
}

#[test]
fn curves_all_is_titled_for_the_methods_it_shows() {
    let (_keep, root) = common::figure_root();
    let dir = root.join("titles");
    let methods = [("gpstps", 1.0), ("gpps-d1", 0.2), ("gpstps-advantage", 0.8)];
    common::write_synthetic(&dir, &methods, 2, 4, 1.0);
    plot_dir(&dir, &FigureOptions::default()).unwrap();
    // `curves-all` shows the reference and the method in no group (not gpps-d1, which is in
    // the fixed-duration group): its title must not claim all methods.
    for figure in ["curves-all", "decisions-all"] {
        let svg = std::fs::read_to_string(dir.join(format!("figures/{figure}.svg"))).unwrap();
        assert!(svg.contains("gpstps-advantage"), "{figure}");
        assert!(!svg.contains("gpps-d1"), "{figure}");
        assert!(!svg.contains("all methods"), "{figure}: {svg}");
        assert!(
            svg.contains("gpstps vs the methods in no group"),
            "{figure}"
        );
    }
    // Without groups it is all of them, and says so.
    let opts = FigureOptions {
        groups: Vec::new(),
        ..FigureOptions::default()
    };
    plot_dir(&dir, &opts).unwrap();
    let svg = std::fs::read_to_string(dir.join("figures/curves-all.svg")).unwrap();
    assert!(svg.contains("gpps-d1") && svg.contains("gpstps vs all methods"));
}

#[test]
fn curves_without_rows_are_refused_unless_every_run_failed() {
    let (_keep, root) = common::figure_root();
    let dir = root.join("all-failed");
    let mut spec = common::Synthetic::new(&[("gpstps", 1.0), ("gpps-d2", 0.3)], 2, 3, 1.0);
    spec.failed = ["gpstps", "gpps-d2"]
        .iter()
        .flat_map(|m| (0..2).map(move |s| (m.to_string(), s)))
        .collect();
    common::write_synthetic_with(&dir, &spec);
    let curves = std::fs::read_to_string(dir.join("curves.csv")).unwrap();
    assert_eq!(curves.lines().count(), 1, "the header only: {curves}");
    // Every run failed (summary.json says so): the figures say that instead of curves.
    let files = plot_dir(&dir, &FigureOptions::default()).unwrap();
    check_files(&files);
    let svg = std::fs::read_to_string(dir.join("figures/curves-fixed-duration.svg")).unwrap();
    assert!(svg.contains("failed (all 2 runs)"), "{svg}");
    // Without a failure to explain it, a curves.csv without rows is damaged.
    std::fs::remove_file(dir.join("summary.json")).unwrap();
    let err = plot_dir(&dir, &FigureOptions::default()).unwrap_err();
    assert!(
        matches!(&err, gpstps_analysis::AnalysisError::EmptyFile { path, .. } if path.ends_with("curves.csv")),
        "{err}"
    );
}
