//! Reading results folders.

mod common;

use gpstps_analysis::data::{load_results, read_curves, read_policy, EvalMode};
use gpstps_analysis::AnalysisError;
use gpstps_format::{FormatError, MethodRole};

#[test]
fn small_folder_parses() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("small");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("curves.csv"),
        "method,seed,iteration,episodes,mean_return\n\
         b,0,0,10,0.5\nb,0,1,20,0.75\na,0,0,10,1\na,1,0,10.0,-1e-2\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("eval.csv"),
        "method,seed,mode,mean_return,std_return,episodes\n\
         a,0,greedy,1.5,0.1,100\na,0,stochastic,1.25,0.2,100\nb,0,greedy,0.5,,\nb,1,greedy,0.25,0,100\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("policy.csv"),
        "method,seed,state,p_action1,duration_mean,duration_std\n\
         a,0,1,,2.4,0.5\na,0,0,0.01,1.2,0.5\n",
    )
    .unwrap();
    let r = load_results(&dir).unwrap();
    // No summary.json: method order = first appearance in curves.csv; name = folder name.
    assert_eq!(r.methods, vec!["b", "a"]);
    assert_eq!(r.name, "small");
    let curves = r.curves.as_ref().unwrap();
    assert_eq!(curves.len(), 4);
    assert_eq!(curves[3].episodes, 10, "10.0 reads as the count 10");
    assert_eq!(curves[3].mean_return, -0.01);
    // Older files without the decisions columns parse, with no decisions.
    assert_eq!(
        (curves[0].mean_decisions, curves[0].mean_ticks),
        (None, None)
    );
    let eval = r.eval.as_ref().unwrap();
    assert_eq!(eval[2].std_return, None);
    assert_eq!(eval[0].mean_decisions, None);
    // No manifest.json: no task, no roles.
    assert_eq!(r.task(), None);
    assert!(r.roles.is_empty());
    assert_eq!(r.eval_by_seed("a", EvalMode::Greedy).get(&0), Some(&1.5));
    assert_eq!(
        r.eval_by_seed("a", EvalMode::Stochastic).get(&0),
        Some(&1.25)
    );
    assert_eq!(r.eval_by_seed("b", EvalMode::Greedy).len(), 2);
    let pol = r.policy_by_seed("a");
    let rows = &pol[&0];
    assert_eq!(rows[0].state, 0.0, "sorted by state");
    assert_eq!(rows[1].p_action1, None, "an empty cell is None");
    assert_eq!(rows[1].duration_mean, Some(2.4));
    assert_eq!(r.seeds(), vec![0, 1]);
}

#[test]
fn decisions_columns_and_run_counts_parse() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    std::fs::write(
        dir.join("curves.csv"),
        "method,seed,iteration,episodes,mean_return,mean_decisions,mean_ticks\n\
         a,0,0,8,-1.5,6.5,21.75\na,0,1,16,0.01,,24\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("eval.csv"),
        "method,seed,mode,mean_return,std_return,episodes,mean_decisions,std_decisions,mean_ticks\n\
         a,0,greedy,0.03,0.04,10,2.2,0.63,8.8\na,1,greedy,0,0,10,,0,60\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("summary.json"),
        r#"{"name":"x","methods":[{"method":"a","runs":2,"failed":1,"greedy":null},
            {"method":"b","runs":0,"failed":3}],
            "failures":[{"method":"a","seed":2,"error":"boom","iterations_done":4},
                        {"method":"c","seed":0,"error":"also"}]}"#,
    )
    .unwrap();
    let r = load_results(dir).unwrap();
    let c = r.curves.as_ref().unwrap();
    assert_eq!(
        (c[0].mean_decisions, c[0].mean_ticks),
        (Some(6.5), Some(21.75))
    );
    assert_eq!(c[1].mean_decisions, None);
    let e = r.eval.as_ref().unwrap();
    assert_eq!(
        (e[0].mean_decisions, e[0].std_decisions, e[0].mean_ticks),
        (Some(2.2), Some(0.63), Some(8.8))
    );
    // The missing decisions of seed 1 are left out.
    let d = r.eval_values_by_seed("a", EvalMode::Greedy, |row| row.mean_decisions);
    assert_eq!(d.into_iter().collect::<Vec<_>>(), vec![(0, 2.2)]);
    assert_eq!(r.failures[0].iterations_done, 4);
    assert_eq!(r.failures[1].iterations_done, 0, "not given: 0");
    // A method only known from its failures is listed too.
    assert_eq!(r.methods, vec!["a", "b", "c"]);
    let counts = r.run_counts("b");
    assert_eq!((counts.succeeded, counts.failed), (Some(0), 3));
    assert!(counts.all_failed(0));
    assert!(!r.run_counts("a").all_failed(2));
    let counts = r.run_counts("c");
    assert_eq!((counts.succeeded, counts.failed), (None, 1));
    assert!(counts.all_failed(0) && !counts.all_failed(1));
}

#[test]
fn manifest_task_and_roles_are_read() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    std::fs::write(
        dir.join("curves.csv"),
        "method,seed,iteration,episodes,mean_return\n",
    )
    .unwrap();
    let methods = vec![("gpstps".to_string(), 1.0), ("gpps-d3".to_string(), 0.0)];
    std::fs::write(
        dir.join("manifest.json"),
        common::manifest_json("x", &common::crane_task(), &methods),
    )
    .unwrap();
    let r = load_results(dir).unwrap();
    let task = r.task().unwrap();
    assert_eq!(task.action_name(1), "scatter");
    assert_eq!(task.tau_max, 6);
    assert_eq!(task.policy_grid.as_ref().map(Vec::len), Some(81));
    assert_eq!(gpstps_analysis::task::state_span(task), Some((0.0, 8.0)));
    assert_eq!(
        r.role("gpps-d3"),
        Some(MethodRole::FixedDuration { duration: 3 })
    );
    assert_eq!(r.role("gpstps"), Some(MethodRole::SelfTriggered));
    // A manifest that is not JSON, or lacks a field: an error naming it.
    for damaged in ["{\"task\": [", "{\"format\": 2, \"task\": {}}"] {
        std::fs::write(dir.join("manifest.json"), damaged).unwrap();
        let err = load_results(dir).unwrap_err();
        assert!(
            matches!(err, AnalysisError::Format(FormatError::JsonRead { .. })),
            "{err}"
        );
        assert!(err.to_string().contains("manifest.json"), "{err}");
    }
    // A newer format: refused by its number.
    std::fs::write(dir.join("manifest.json"), "{\"format\": 3}").unwrap();
    let err = load_results(dir).unwrap_err().to_string();
    assert!(
        err.contains("manifest.json") && err.contains("format 3"),
        "{err}"
    );
}

#[test]
fn a_format_1_folder_reads_with_roles_from_its_config() {
    let fixture =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/format1-crane");
    let r = load_results(&fixture).unwrap();
    assert_eq!(r.methods, vec!["gpstps", "gpps-d1", "gpps-d3"]);
    assert_eq!(
        r.manifest.as_ref().unwrap().format,
        gpstps_format::MANIFEST_FORMAT
    );
    assert_eq!(r.role("gpstps"), Some(MethodRole::SelfTriggered));
    assert_eq!(
        r.role("gpps-d1"),
        Some(MethodRole::FixedDuration { duration: 1 })
    );
    assert_eq!(
        r.role("gpps-d3"),
        Some(MethodRole::FixedDuration { duration: 3 })
    );
    assert_eq!(r.task().unwrap().action_names, vec!["grasp", "scatter"]);
    assert_eq!(r.seeds(), vec![0, 1]);
    assert_eq!(r.eval.as_ref().unwrap().len(), 3 * 2 * 2);
    // Without its config, a format-1 manifest's roles are unknown: refused, naming both.
    let tmp = tempfile::tempdir().unwrap();
    for f in ["manifest.json", "eval.csv"] {
        std::fs::copy(fixture.join(f), tmp.path().join(f)).unwrap();
    }
    let err = load_results(tmp.path()).unwrap_err().to_string();
    assert!(
        err.contains("config.toml") && err.contains("format 1") && err.contains("manifest.json"),
        "{err}"
    );
}

#[test]
fn synthetic_folder_uses_summary_order() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("setting1");
    let methods = common::paper_methods();
    common::write_synthetic(&dir, &methods, 3, 5, 1.2);
    let r = load_results(&dir).unwrap();
    assert_eq!(r.methods.len(), 10);
    assert_eq!(r.methods[0], "gpstps");
    assert_eq!(r.methods[9], "nn-stps-h300");
    assert_eq!(r.curves.as_ref().unwrap().len(), 10 * 3 * 5);
    assert_eq!(r.eval.as_ref().unwrap().len(), 10 * 3 * 2);
    assert_eq!(r.policy.as_ref().unwrap().len(), 10 * 3 * 81);
    assert!(r.failures.is_empty());
}

#[test]
fn summary_failures_are_read() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    std::fs::write(
        dir.join("curves.csv"),
        "method,seed,iteration,episodes,mean_return\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("summary.json"),
        r#"{"name":"exp","methods":[{"method":"z"},{"method":"y"}],
            "failures":[{"method":"y","seed":3,"error":"diverged"}]}"#,
    )
    .unwrap();
    let r = load_results(dir).unwrap();
    assert_eq!(r.name, "exp");
    assert_eq!(r.methods, vec!["z", "y"]);
    assert_eq!(r.failures.len(), 1);
    assert_eq!(
        (r.failures[0].seed, r.failures[0].error.as_str()),
        (3, "diverged")
    );
}

#[test]
fn errors_name_the_file() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    // Missing file.
    let err = read_curves(&dir.join("curves.csv")).unwrap_err();
    assert!(matches!(err, AnalysisError::MissingFile { .. }));
    assert!(err.to_string().contains("curves.csv"), "{err}");
    // Missing folder.
    let err = load_results(&dir.join("nope")).unwrap_err();
    assert!(err.to_string().contains("nope"), "{err}");
    // A bad number.
    std::fs::write(
        dir.join("curves.csv"),
        "method,seed,iteration,episodes,mean_return\na,0,0,10,abc\n",
    )
    .unwrap();
    let err = load_results(dir).unwrap_err();
    assert!(matches!(
        err,
        AnalysisError::Format(FormatError::CsvRead { .. })
    ));
    assert!(err.to_string().contains("curves.csv"), "{err}");
    // A missing column.
    std::fs::write(dir.join("policy.csv"), "method,seed,p_action1\na,0,0.5\n").unwrap();
    let err = read_policy(&dir.join("policy.csv")).unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("policy.csv") && msg.contains("state"), "{msg}");
    // Invalid JSON.
    std::fs::write(
        dir.join("curves.csv"),
        "method,seed,iteration,episodes,mean_return\n",
    )
    .unwrap();
    std::fs::remove_file(dir.join("policy.csv")).unwrap();
    std::fs::write(dir.join("summary.json"), "{not json").unwrap();
    let err = load_results(dir).unwrap_err();
    assert!(err.to_string().contains("summary.json"), "{err}");
}

#[test]
fn a_number_that_is_not_finite_is_an_error_naming_file_row_and_column() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    std::fs::write(
        dir.join("curves.csv"),
        "method,seed,iteration,episodes,mean_return\na,0,0,10,1\n",
    )
    .unwrap();
    for (file, text, row, column) in [
        (
            "eval.csv",
            "method,seed,mode,mean_return,std_return,episodes\n\
             a,0,greedy,1.5,0.1,100\na,1,greedy,NaN,0,100\n",
            2,
            "mean_return",
        ),
        (
            "curves.csv",
            "method,seed,iteration,episodes,mean_return,mean_decisions\n\
             a,0,0,10,1,2\na,0,1,20,1,inf\na,0,2,30,1,2\n",
            2,
            "mean_decisions",
        ),
        (
            "policy.csv",
            "method,seed,state,p_action1,duration_mean,duration_std\n\
             a,0,0,0.5,1,1\na,0,1,0.5,1,1\na,0,2,0.5,-inf,1\n",
            3,
            "duration_mean",
        ),
    ] {
        let path = dir.join(file);
        let before = std::fs::read(&path).ok();
        std::fs::write(&path, text).unwrap();
        let err = load_results(dir).unwrap_err();
        match &err {
            AnalysisError::Format(FormatError::NonFinite {
                path: p,
                row: r,
                column: c,
                ..
            }) => assert_eq!((p, *r, *c), (&path, row, column), "{err}"),
            other => panic!("{file}: {other}"),
        }
        let message = err.to_string();
        assert!(
            message.contains(file)
                && message.contains(&format!("row {row}"))
                && message.contains(column),
            "{message}"
        );
        match before {
            Some(b) => std::fs::write(&path, b).unwrap(),
            None => std::fs::remove_file(&path).unwrap(),
        }
    }
    load_results(dir).expect("the folder reads again once the numbers are finite");
}
