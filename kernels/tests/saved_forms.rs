//! The shipped kernels' serialised forms, values and gradients, bit for bit (saved results
//! hold these kernels, and a resumed run must compute exactly what the killed one would
//! have): a change to any of them is a numerics change, to be made on purpose and its
//! learning figures re-measured.
//! The fingerprint is FNV-1a over a text of JSON forms, the bits of values and of every
//! vector-Jacobian product on fixed inputs, and the error messages of bad saved forms.

use gpstps_kernels::{Kernel, Matern52Ard, SquaredExponentialArd};
use ndarray::{s, Array2, ShapeBuilder};

fn points(n: usize, d: usize, seed: u64) -> Array2<f64> {
    let mut state = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
    Array2::from_shape_fn((n, d), |_| {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64) * 4.0 - 2.0
    })
}

fn bits<'a>(v: impl IntoIterator<Item = &'a f64>) -> Vec<u64> {
    v.into_iter().map(|x| x.to_bits()).collect()
}

fn fingerprint_text() -> String {
    let mut out = String::new();
    let kernels: Vec<Box<dyn Kernel>> = vec![
        Box::new(SquaredExponentialArd::new(1.3, vec![0.7, 1.9]).unwrap()),
        Box::new(Matern52Ard::new(1.1, vec![0.9, 1.4]).unwrap()),
    ];
    for k in &kernels {
        let p: Vec<f64> = k.params().iter().map(|t| t + 0.1).collect();
        let mut stepped = k.clone();
        stepped.set_params(&p).unwrap();
        for k in [k.clone(), stepped] {
            out += &serde_json::to_string(&k).unwrap();
            out += "\n";
            let x1 = points(7, 2, 1);
            let mut x2 = points(9, 2, 2);
            x2.row_mut(3).assign(&x1.row(2));
            let dk = points(7, 9, 3);
            let (a, b, d) = (x1.view(), x2.view(), dk.view());
            let m = k.matrix(a, b).unwrap();
            out += &format!("{:?}\n", bits(&m));
            out += &format!("{:?}\n", bits(&k.param_vjp(a, b, d).unwrap()));
            out += &format!("{:?}\n", bits(&k.input_vjp(a, b, d).unwrap()));
            let (g, gx) = k.fused_vjp(a, b, m.view(), d).unwrap();
            out += &format!("{:?} {:?}\n", bits(&g), bits(&gx));
            let mut mf = Array2::zeros(m.raw_dim().f());
            k.matrix_into(a, b, mf.view_mut()).unwrap();
            let mut dkf = Array2::zeros(dk.raw_dim().f());
            dkf.assign(&dk);
            let (g, gx) = k.fused_vjp(a, b, mf.view(), dkf.view()).unwrap();
            out += &format!("{:?} {:?}\n", bits(&g), bits(&gx));
            out += &format!(
                "{:?} {:?}\n",
                k.diag(a).unwrap(),
                k.diag_param_vjp(a, dk.row(0).slice(s![..7])).unwrap()
            );
            out += &format!("{}\n", k.eval(&[0.3, -0.2], &[1.1, 0.4]).unwrap().to_bits());
        }
    }
    for bad in [
        r#"{"type":"se_ard","variance":-2.0,"lengthscales":[0.5]}"#,
        r#"{"type":"matern52_ard","variance":2.0,"lengthscales":[0.5],"log_variance":0.1}"#,
        r#"{"type":"se_ard","variance":2.0,"lengthscales":[0.5],"x":1}"#,
    ] {
        out += &format!(
            "{}\n",
            serde_json::from_str::<Box<dyn Kernel>>(bad).unwrap_err()
        );
    }
    out
}

fn fnv1a(text: &str) -> u64 {
    text.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

#[test]
fn shipped_kernels_are_bit_identical() {
    let text = fingerprint_text();
    assert!(text.starts_with(r#"{"type":"se_ard","variance":1.3,"lengthscales":[0.7,1.9]}"#));
    assert_eq!(text.len(), 11321, "{text}");
    assert_eq!(fnv1a(&text), 0x4ec8_6921_48ad_31c9, "{text}");
}
