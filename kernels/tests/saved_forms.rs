//! The shipped kernels' serialised forms, values and gradients, bit for bit (saved results
//! hold these kernels, and a resumed run must compute exactly what the killed one would
//! have): a change to any of them is a numerics change, to be made on purpose and its
//! learning figures re-measured.
//!
//! The expected values are in `saved_forms.json` beside this file: for each kernel, as built
//! and after a step of every unconstrained parameter, its JSON form, its matrix, every
//! vector-Jacobian product (the fused one from row- and from column-major arrays), its
//! diagonal and a single evaluation on fixed inputs; and the error messages of bad saved
//! forms. Numbers are compared bit for bit (the file holds each `f64` in its shortest exact
//! decimal form) and a failure lists each entry that differs by its path. After a deliberate
//! change, `GPSTPS_WRITE_FIXTURES=1 cargo test -p gpstps-kernels --test saved_forms` writes
//! the file again from the code.

use gpstps_kernels::{Kernel, Matern52Ard, SquaredExponentialArd};
use ndarray::{s, Array2, ArrayView1, ArrayView2, ShapeBuilder};
use serde_json::{json, Value};
use std::path::PathBuf;

fn points(n: usize, d: usize, seed: u64) -> Array2<f64> {
    let mut state = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
    Array2::from_shape_fn((n, d), |_| {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64) * 4.0 - 2.0
    })
}

fn rows(a: ArrayView2<f64>) -> Value {
    a.rows().into_iter().map(|r| r.to_vec()).collect()
}

fn vector(v: ArrayView1<f64>) -> Value {
    v.to_vec().into()
}

/// What one kernel computes on the fixed inputs, in the fixture's layout.
fn entry(k: &dyn Kernel) -> Value {
    let text = serde_json::to_string(k).unwrap();
    let form: Value = serde_json::from_str(&text).unwrap();
    let x1 = points(7, 2, 1);
    let mut x2 = points(9, 2, 2);
    // One coincident pair, to exercise r = 0.
    x2.row_mut(3).assign(&x1.row(2));
    let dk = points(7, 9, 3);
    let (a, b, d) = (x1.view(), x2.view(), dk.view());
    let m = k.matrix(a, b).unwrap();
    let (g, gx) = k.fused_vjp(a, b, m.view(), d).unwrap();
    let mut mf = Array2::zeros(m.raw_dim().f());
    k.matrix_into(a, b, mf.view_mut()).unwrap();
    let mut dkf = Array2::zeros(dk.raw_dim().f());
    dkf.assign(&dk);
    let (gf, gxf) = k.fused_vjp(a, b, mf.view(), dkf.view()).unwrap();
    json!({
        "form": form,
        "matrix": rows(m.view()),
        "param_vjp": k.param_vjp(a, b, d).unwrap(),
        "input_vjp": rows(k.input_vjp(a, b, d).unwrap().view()),
        "fused_vjp": { "params": g, "inputs": rows(gx.view()) },
        "fused_vjp_column_major": { "params": gf, "inputs": rows(gxf.view()) },
        "diag": vector(k.diag(a).unwrap().view()),
        "diag_param_vjp": k.diag_param_vjp(a, dk.row(0).slice(s![..7])).unwrap(),
        "eval": k.eval(&[0.3, -0.2], &[1.1, 0.4]).unwrap(),
    })
}

/// Everything the fixture holds, computed by the code under test.
fn computed() -> Value {
    let kernels: Vec<(&str, Box<dyn Kernel>)> = vec![
        (
            "se_ard",
            Box::new(SquaredExponentialArd::new(1.3, vec![0.7, 1.9]).unwrap()),
        ),
        (
            "matern52_ard",
            Box::new(Matern52Ard::new(1.1, vec![0.9, 1.4]).unwrap()),
        ),
    ];
    let mut entries = serde_json::Map::new();
    for (name, k) in &kernels {
        let p: Vec<f64> = k.params().iter().map(|t| t + 0.1).collect();
        let mut stepped = k.clone();
        stepped.set_params(&p).unwrap();
        entries.insert(format!("{name} as built"), entry(k.as_ref()));
        entries.insert(
            format!("{name} after a step of 0.1 in every parameter"),
            entry(stepped.as_ref()),
        );
    }
    let bad_forms: Vec<Value> = [
        r#"{"type":"se_ard","variance":-2.0,"lengthscales":[0.5]}"#,
        r#"{"type":"matern52_ard","variance":2.0,"lengthscales":[0.5],"log_variance":0.1}"#,
        r#"{"type":"se_ard","variance":2.0,"lengthscales":[0.5],"x":1}"#,
    ]
    .into_iter()
    .map(|bad| {
        let error = serde_json::from_str::<Box<dyn Kernel>>(bad).unwrap_err();
        json!({ "form": bad, "error": error.to_string() })
    })
    .collect();
    json!({ "kernels": entries, "bad_forms": bad_forms })
}

/// Every difference between `expected` and `found` under `path`, numbers compared bit for
/// bit.
fn differences(path: &str, expected: &Value, found: &Value, out: &mut Vec<String>) {
    match (expected, found) {
        (Value::Object(e), Value::Object(f)) => {
            for (key, ev) in e {
                match f.get(key) {
                    Some(fv) => differences(&format!("{path}.{key}"), ev, fv, out),
                    None => out.push(format!("{path}.{key}: missing (expected {ev})")),
                }
            }
            for (key, fv) in f {
                if !e.contains_key(key) {
                    out.push(format!("{path}.{key}: not expected (found {fv})"));
                }
            }
        }
        (Value::Array(e), Value::Array(f)) => {
            if e.len() != f.len() {
                out.push(format!(
                    "{path}: expected {} entries, found {}",
                    e.len(),
                    f.len()
                ));
            }
            for (i, (ev, fv)) in e.iter().zip(f).enumerate() {
                differences(&format!("{path}[{i}]"), ev, fv, out);
            }
        }
        (Value::Number(e), Value::Number(f)) => {
            let bits = |n: &serde_json::Number| n.as_f64().map(f64::to_bits);
            if bits(e) != bits(f) {
                out.push(format!("{path}: expected {e}, found {f}"));
            }
        }
        (e, f) => {
            if e != f {
                out.push(format!("{path}: expected {e}, found {f}"));
            }
        }
    }
}

/// `value` as indented JSON with each list of numbers or strings on one line, so that a
/// matrix reads as one row per line.
fn readable(value: &Value, indent: usize, out: &mut String) {
    let pad = "  ".repeat(indent + 1);
    match value {
        Value::Object(map) => {
            out.push_str("{\n");
            for (i, (key, v)) in map.iter().enumerate() {
                out.push_str(&format!("{pad}{}: ", Value::from(key.as_str())));
                readable(v, indent + 1, out);
                out.push_str(if i + 1 < map.len() { ",\n" } else { "\n" });
            }
            out.push_str(&format!("{}}}", "  ".repeat(indent)));
        }
        Value::Array(items) if items.iter().any(|v| v.is_array() || v.is_object()) => {
            out.push_str("[\n");
            for (i, v) in items.iter().enumerate() {
                out.push_str(&pad);
                readable(v, indent + 1, out);
                out.push_str(if i + 1 < items.len() { ",\n" } else { "\n" });
            }
            out.push_str(&format!("{}]", "  ".repeat(indent)));
        }
        Value::Array(items) => {
            let items: Vec<String> = items.iter().map(Value::to_string).collect();
            out.push_str(&format!("[{}]", items.join(", ")));
        }
        scalar => out.push_str(&scalar.to_string()),
    }
}

#[test]
fn shipped_kernels_match_the_fixture_bit_for_bit() {
    let file = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/saved_forms.json");
    let found = computed();
    if std::env::var_os("GPSTPS_WRITE_FIXTURES").is_some() {
        let mut text = String::new();
        readable(&found, 0, &mut text);
        text.push('\n');
        std::fs::write(&file, text).unwrap();
    }
    let text = std::fs::read_to_string(&file)
        .unwrap_or_else(|e| panic!("reading {}: {e}", file.display()));
    let expected: Value =
        serde_json::from_str(&text).unwrap_or_else(|e| panic!("parsing {}: {e}", file.display()));
    let mut diffs = Vec::new();
    differences("", &expected, &found, &mut diffs);
    const SHOWN: usize = 40;
    assert!(
        diffs.is_empty(),
        "{} entries differ from {}:\n{}{}",
        diffs.len(),
        file.display(),
        diffs[..diffs.len().min(SHOWN)].join("\n"),
        if diffs.len() > SHOWN { "\n..." } else { "" }
    );
}

#[test]
fn the_comparison_names_each_difference() {
    let expected = json!({ "a": [1.0, 2.0], "b": { "c": "x" }, "d": 0.1 });
    let found = json!({ "a": [1.0, 2.000_000_000_000_000_4], "b": { "c": "y" }, "e": 1 });
    let mut diffs = Vec::new();
    differences("", &expected, &found, &mut diffs);
    assert_eq!(
        diffs,
        [
            ".a[1]: expected 2.0, found 2.0000000000000004",
            ".b.c: expected \"x\", found \"y\"",
            ".d: missing (expected 0.1)",
            ".e: not expected (found 1)",
        ]
    );
}
