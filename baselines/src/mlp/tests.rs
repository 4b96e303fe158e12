//! The burn network and heads against plain `f64` computations written out here.

use super::net::read;
use super::*;
use burn::tensor::{Device, Tensor, TensorData};

fn settings() -> NetSettings {
    NetSettings {
        hidden: 7,
        activation: Activation::Tanh,
        learning_rate: 0.01,
        epochs: 5,
        batch_size: 0,
        init: Init::XavierUniform,
        output_scale: 1.0,
        seed: 3,
        input_scaling: InputScaling::FirstFit,
        warm_start: true,
    }
}

/// `y = x W + b` with `W` row-major `[fan_in, fan_out]`.
fn dense(x: &[f64], w: &[f32], b: &[f32], out: usize) -> Vec<f64> {
    let mut y: Vec<f64> = b.iter().map(|&v| f64::from(v)).collect();
    for (xi, row) in x.iter().zip(w.chunks_exact(out)) {
        for (yj, wij) in y.iter_mut().zip(row) {
            *yj += xi * f64::from(*wij);
        }
    }
    y
}

fn plain_forward(p: &MlpParams, z: &[f64], act: Activation) -> Vec<f64> {
    let f = |v: f64| match act {
        Activation::Tanh => v.tanh(),
        Activation::Relu => v.max(0.0),
    };
    let h1: Vec<f64> = dense(z, &p.w1, &p.b1, p.hidden)
        .into_iter()
        .map(f)
        .collect();
    let h2: Vec<f64> = dense(&h1, &p.w2, &p.b2, p.hidden)
        .into_iter()
        .map(f)
        .collect();
    dense(&h2, &p.w3, &p.b3, p.output_dim)
}

fn plain_log_lik(head: &Head, out: &[f64], y: &[f32], rho: &[f32]) -> f64 {
    match head {
        Head::Categorical { min_prob } => {
            let p = categorical_probs(out, *min_prob);
            p.iter().zip(y).map(|(p, y)| f64::from(*y) * p.ln()).sum()
        }
        Head::Gaussian {
            min_std,
            offset,
            scale,
        } => (0..out.len())
            .map(|k| {
                let mu = offset[k] + scale[k] * out[k];
                let sd = scale[k] * (min_std + softplus(f64::from(rho[k])));
                let z = (f64::from(y[k]) - mu) / sd;
                -0.5 * z * z - sd.ln() - 0.5 * (2.0 * std::f64::consts::PI).ln()
            })
            .sum(),
    }
}

/// A state with non-zero hidden biases, so that every parameter matters.
fn state_with_biases(cfg: &NetSettings, d: usize, out_bias: &[f64], rho: Vec<f32>) -> NetState {
    let mut p = cfg.init_state(d, out_bias, rho.clone()).params().clone();
    p.b1.iter_mut()
        .enumerate()
        .for_each(|(i, b)| *b = 0.1 * i as f32 - 0.3);
    p.b2.iter_mut()
        .enumerate()
        .for_each(|(i, b)| *b = 0.05 * i as f32);
    NetState::new(p, rho, None, 0)
}

#[test]
fn burn_forward_matches_a_plain_forward() {
    for act in [Activation::Tanh, Activation::Relu] {
        let state = state_with_biases(&settings(), 3, &[0.1, -0.2], Vec::new());
        let xs: Vec<f64> = (0..12).map(|i| (i as f64 * 0.37).sin() * 2.0).collect();
        let batch = state.output(&xs, act).expect("a forward pass");
        for (row, bo) in xs.chunks_exact(3).zip(batch.chunks_exact(2)) {
            let x32: Vec<f64> = row.iter().map(|&v| f64::from(v as f32)).collect();
            let plain = plain_forward(state.params(), &x32, act);
            let one = state.output(row, act).expect("a forward pass");
            assert_eq!(one, bo, "one row alone gives the batch's result");
            for (p, b) in plain.iter().zip(bo) {
                assert!((p - b).abs() < 1e-5, "{act:?}: plain {p} vs burn {b}");
            }
        }
    }
}

#[test]
fn burn_nll_matches_the_closed_form_log_likelihood() {
    let cfg = settings();
    let heads = [
        (
            Head::Categorical { min_prob: 0.0 },
            vec![],
            vec![1.0f32, 0.0, 0.0, 1.0],
        ),
        (
            Head::Categorical { min_prob: 0.05 },
            vec![],
            vec![0.0, 1.0, 1.0, 0.0],
        ),
        (
            Head::Gaussian {
                min_std: 0.2,
                offset: vec![1.0, -1.0],
                scale: vec![2.0, 0.5],
            },
            vec![0.3f32, -0.7],
            vec![1.5, -0.2, 0.0, 0.4],
        ),
    ];
    for (head, rho, y) in heads {
        let state = state_with_biases(&cfg, 1, &[0.2, -0.1], rho);
        let xs = [0.5f64, -1.5];
        let dev = Device::flex();
        let xt = Tensor::<2>::from_data(TensorData::new(vec![0.5f32, -1.5], [2, 1]), &dev);
        let yt = Tensor::<2>::from_data(TensorData::new(y.clone(), [2, 2]), &dev);
        let rt = (!state.rho.is_empty())
            .then(|| Tensor::<1>::from_data(TensorData::new(state.rho.clone(), [2]), &dev));
        let out = state.net().expect("a network").forward(xt, cfg.activation);
        let nll = read(head.nll(out, yt, rt, &dev)).expect("readable");
        let mut weighted = 0.0;
        let w = [1.0, 3.0];
        for i in 0..2 {
            let plain_out = plain_forward(state.params(), &xs[i..i + 1], cfg.activation);
            let ll = plain_log_lik(&head, &plain_out, &y[2 * i..2 * i + 2], &state.rho);
            assert!(
                (ll + f64::from(nll[i])).abs() < 1e-4,
                "{head:?}: {ll} vs {}",
                -nll[i]
            );
            weighted += w[i] * ll / 4.0;
        }
        let data = TrainData {
            x: xs.to_vec(),
            d: 1,
            y: y.clone(),
            k: 2,
            w: w.to_vec(),
        };
        let mean = data
            .mean_log_lik(&state, &head, &cfg)
            .expect("a log-likelihood");
        assert!(
            (mean - weighted).abs() < 1e-4,
            "{head:?}: {mean} vs {weighted}"
        );
    }
}

#[test]
fn weights_round_trip_through_the_modules() {
    let state = state_with_biases(&settings(), 4, &[0.3, 0.1, -0.4], vec![]);
    let back = state
        .net()
        .expect("a network")
        .to_params()
        .expect("readable");
    assert_eq!(&back, state.params());
}

#[test]
fn malformed_weights_are_an_error() {
    let mut p = settings().init_state(2, &[0.0], vec![]).params().clone();
    p.w2.pop();
    let state = NetState::new(p, vec![], None, 0);
    assert!(matches!(state.net(), Err(PolicyError::Incompatible(_))));
    assert!(state.output(&[0.1, 0.2], Activation::Tanh).is_err());
}

#[test]
fn weighted_scaler() {
    let s = Scaler::from_data(&[0.0, 5.0, 2.0, 5.0, 100.0, 5.0], 2, &[1.0, 1.0, 0.0]);
    assert_eq!(s.shift, vec![1.0, 5.0]);
    assert_eq!(s.scale, vec![1.0, 1.0]);
}

#[test]
fn softplus_inverse() {
    for y in [1e-3, 0.5, 3.0, 25.0] {
        assert!((softplus(softplus_inv(y)) - y).abs() < 1e-9 * y.max(1.0));
    }
}
