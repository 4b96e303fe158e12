//! `stps gp FILE.json` on inputs at the limits of `f64`: a non-finite output is an error naming
//! the entry, never a `null` printed with success.

mod common;
use common::{stps, succeeds};

const INPUT: &str = r#"{
    "X": [[0.0], [1.0], [2.0], [3.5]], "y": [0.1, 0.9, 2.1, 2.9], "w": [1.0, 0.5, 2.0, 1.0],
    "Z": [[0.5], [2.5]], "kernel_variance": 1.3, "lengthscales": [1.1], "noise_variance": 0.2,
    "mean": 0.3, "jitter": 1e-6, "Xtest": [[1.5], [4.0]]
}"#;

#[test]
fn non_finite_gradient_fails_naming_the_entry() {
    let dir = common::temp_dir_in("gp_inspect", "limits");
    let good = dir.join("good.json");
    std::fs::write(&good, INPUT).unwrap();
    let output = succeeds(stps().args(["gp", good.to_str().unwrap()]));
    assert!(!String::from_utf8_lossy(&output.stdout).contains("null"));

    // Pseudo-inputs whose distance overflows: the bound is finite, the lengthscale gradient
    // is not.
    let extreme = dir.join("extreme.json");
    std::fs::write(
        &extreme,
        INPUT.replace(r#""Z": [[0.5], [2.5]]"#, r#""Z": [[1e308], [-1e308]]"#),
    )
    .unwrap();
    let o = stps()
        .args(["gp", extreme.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success(),
        "a non-finite output was accepted: {err}"
    );
    assert!(
        o.stdout.is_empty(),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert!(err.contains("grad.lengthscales[0]"), "{err}");
    assert!(err.contains("not finite"), "{err}");
    assert!(err.contains("extreme.json"), "{err}");
}
