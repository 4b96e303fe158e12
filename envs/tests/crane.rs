//! Hand-checked tick-by-tick sequences of the crane, config handling, and cheap versions of
//! the crane's reference figures (docs/tasks.md, "Reference figures").

use gpstps_core::{Action, ActionSpace, EnvError, EnvSpec, Environment, Step, TickContext};
use gpstps_envs::{
    fixed_duration_rule, mean_return, run_rule, threshold_rule, Crane, CraneSpec, GRASP, SCATTER,
};

const TOL: f64 = 1e-12;

fn time_reward(u: f64) -> f64 {
    (-0.004 * (u - 30.0) * (u - 30.0)).exp()
}

fn action_reward(s0: f64, tau: f64) -> f64 {
    s0.min(tau) - 1.5 * (s0 - tau).abs()
}

/// Step one whole segment of `action` for `tau` ticks from tick `tick0`; returns every step.
fn segment(env: &mut dyn Environment, action: usize, tau: u32, tick0: usize) -> Vec<Step> {
    (0..tau)
        .map(|k| {
            let ctx = TickContext {
                tick: tick0 + k as usize,
                starts_segment: k == 0,
                remaining: tau - k,
                segment_duration: tau,
            };
            env.step(&Action::Discrete(action), &ctx)
                .expect("consistent contexts are accepted")
        })
        .collect()
}

fn noiseless(setting: u32) -> Crane {
    let mut spec = CraneSpec::setting(setting);
    spec.noise_variance = 0.0;
    spec.build().expect("valid spec")
}

fn assert_running(step: &Step) {
    assert_eq!(step.reward, 0.0);
    assert!(!step.terminated && !step.truncated, "{step:?}");
}

#[test]
fn grasp_one_then_scatter_ceil_terminates_with_hand_computed_return() {
    let spec = CraneSpec::setting(1);
    let mut checked = 0;
    for seed in 0..20 {
        let mut env = spec.build().expect("valid spec");
        assert_eq!(env.reset(seed), vec![0.0]);
        let grasp = segment(&mut env, GRASP, 1, 0);
        assert_running(&grasp[0]);
        let s = grasp[0].observation[0];
        assert!(s >= 0.0);
        assert_eq!(env.weight(), s);
        assert_eq!(env.elapsed_seconds(), 10.0);
        if s == 0.0 {
            continue;
        }
        let c = s.ceil() as u32;
        let steps = segment(&mut env, SCATTER, c, 1);
        for (k, step) in steps.iter().enumerate() {
            let expected = (s - (k + 1) as f64).max(0.0);
            assert!((step.observation[0] - expected).abs() < TOL, "{step:?}");
            if k + 1 < c as usize {
                assert_running(step);
            }
        }
        let last = steps.last().expect("c >= 1");
        assert_eq!(last.observation, vec![0.0]);
        assert!(last.terminated && !last.truncated);
        let u = 10.0 + 5.0 * f64::from(c);
        let expected = time_reward(u) * action_reward(s, f64::from(c));
        assert!(
            (last.reward - expected).abs() < TOL,
            "{} vs {expected}",
            last.reward
        );
        assert_eq!(env.elapsed_seconds(), u);
        checked += 1;
    }
    assert!(checked >= 15);
}

#[test]
fn scatter_from_empty_terminates_with_minus_alpha_tau() {
    let mut env = CraneSpec::setting(2).make().expect("valid spec");
    env.reset(3);
    let steps = segment(env.as_mut(), SCATTER, 3, 0);
    assert_running(&steps[0]);
    assert_running(&steps[1]);
    let last = &steps[2];
    assert!(last.terminated && !last.truncated);
    assert_eq!(last.observation, vec![0.0]);
    let expected = time_reward(15.0) * (-1.5 * 3.0);
    assert!((last.reward - expected).abs() < TOL);
    // A one-tick scatter at s = 0 as well.
    env.reset(4);
    let one = segment(env.as_mut(), SCATTER, 1, 0);
    assert!(one[0].terminated);
    assert!((one[0].reward - time_reward(5.0) * -1.5).abs() < TOL);
}

#[test]
fn partial_scatter_leaves_s_minus_tau_and_both_segments_earn() {
    let mut env = noiseless(2);
    env.reset(0);
    let grasp = segment(&mut env, GRASP, 3, 0);
    assert_eq!(grasp[0].observation, vec![0.0]);
    assert_eq!(grasp[1].observation, vec![0.0]);
    assert_eq!(grasp[2].observation, vec![5.0]);
    grasp.iter().for_each(assert_running);
    let first = segment(&mut env, SCATTER, 2, 3);
    assert_eq!(first[0].observation, vec![4.0]);
    assert_eq!(first[1].observation, vec![3.0]);
    first.iter().for_each(assert_running);
    assert!((env.action_reward_sum() - action_reward(5.0, 2.0)).abs() < TOL);
    let second = segment(&mut env, SCATTER, 3, 5);
    let last = &second[2];
    assert!(last.terminated && !last.truncated);
    let u = 30.0 + 10.0 + 15.0;
    let expected = time_reward(u) * (action_reward(5.0, 2.0) + action_reward(3.0, 3.0));
    assert!((last.reward - expected).abs() < TOL);
    assert_eq!(env.ticks(), 8);
}

#[test]
fn scatter_longer_than_the_load_still_runs_to_its_end() {
    let mut env = noiseless(1);
    env.reset(0);
    segment(&mut env, GRASP, 2, 0);
    let steps = segment(&mut env, SCATTER, 5, 2);
    for step in &steps[..4] {
        assert_running(step);
    }
    assert_eq!(steps[3].observation, vec![0.0]);
    assert!(steps[4].terminated);
    let expected = time_reward(20.0 + 25.0) * action_reward(3.0, 5.0);
    assert!((steps[4].reward - expected).abs() < TOL);
}

#[test]
fn grasp_tables_of_both_settings_and_an_explicit_table() {
    for tau in 1..=6u32 {
        for (setting, expected) in [
            (1, 3.0),
            (2, [2.0, 3.0, 5.0, 5.0, 5.0, 5.0][tau as usize - 1]),
        ] {
            let mut env = noiseless(setting);
            env.reset(u64::from(tau));
            let steps = segment(&mut env, GRASP, tau, 0);
            for step in &steps[..steps.len() - 1] {
                assert_eq!(step.observation, vec![0.0]);
                assert_running(step);
            }
            let last = steps.last().expect("tau >= 1");
            assert_eq!(
                last.observation,
                vec![expected],
                "setting {setting}, tau {tau}"
            );
            assert_running(last);
            assert_eq!(env.elapsed_seconds(), 10.0 * f64::from(tau));
        }
    }
    let mut spec = CraneSpec::setting(7); // ignored when grasp_gain is given
    spec.grasp_gain = Some(vec![1.0, 2.5]);
    spec.noise_variance = 0.0;
    let mut env = spec.build().expect("explicit table");
    assert_eq!(env.grasp_gain(1), 1.0);
    assert_eq!(env.grasp_gain(2), 2.5);
    assert_eq!(env.grasp_gain(9), 2.5);
    env.reset(0);
    segment(&mut env, GRASP, 1, 0);
    let steps = segment(&mut env, GRASP, 4, 1);
    assert_eq!(steps[3].observation, vec![3.5]);
}

#[test]
fn truncation_at_tick_sixty_pays_the_return() {
    let mut spec = CraneSpec::setting(1);
    spec.noise_variance = 0.0;
    spec.beta = 1e-6;
    let mut env = spec.build().expect("valid spec");
    env.reset(0);
    let mut expected_sum = 0.0;
    for k in 1..=30 {
        let g = segment(&mut env, GRASP, 1, 2 * k - 2);
        assert_running(&g[0]);
        let sc = segment(&mut env, SCATTER, 1, 2 * k - 1);
        expected_sum += action_reward(f64::from(2 * k as u32 + 1), 1.0);
        assert_eq!(sc[0].observation, vec![f64::from(2 * k as u32)]);
        if k < 30 {
            assert_running(&sc[0]);
        } else {
            assert!(sc[0].truncated && !sc[0].terminated);
            let expected = (-1e-6 * (450.0f64 - 30.0).powi(2)).exp() * expected_sum;
            assert!(
                (sc[0].reward - expected).abs() < 1e-9,
                "{} vs {expected}",
                sc[0].reward
            );
            assert_eq!(expected_sum, -1365.0);
        }
    }
    assert_eq!(env.ticks(), 60);
    let err = env
        .step(
            &Action::Discrete(GRASP),
            &TickContext {
                tick: 60,
                starts_segment: true,
                remaining: 1,
                segment_duration: 1,
            },
        )
        .expect_err("stepping after the end is refused");
    assert!(matches!(err, EnvError::Other(_)));
}

#[test]
fn default_truncation_with_grasps_only_pays_zero() {
    let mut env = CraneSpec::setting(2).make().expect("valid spec");
    env.reset(11);
    for t in 0..60 {
        let step = segment(env.as_mut(), GRASP, 1, t).remove(0);
        if t < 59 {
            assert_running(&step);
        } else {
            assert!(step.truncated && !step.terminated);
            assert_eq!(step.reward, 0.0);
        }
    }
}

fn ctx(tick: usize, starts_segment: bool, remaining: u32, segment_duration: u32) -> TickContext {
    TickContext {
        tick,
        starts_segment,
        remaining,
        segment_duration,
    }
}

#[test]
fn segments_cut_by_truncation_close_with_the_ticks_they_ran() {
    // A scatter of 6 started at tick 2 of 5: runs 4 ticks, empties the bucket, is cut.
    let mut spec = CraneSpec::setting(1);
    spec.noise_variance = 0.0;
    spec.max_ticks = 5;
    let mut env = spec.build().expect("valid spec");
    env.reset(0);
    segment(&mut env, GRASP, 1, 0);
    let sc = Action::Discrete(SCATTER);
    for (k, rem) in [6u32, 5, 4].into_iter().enumerate() {
        let step = env.step(&sc, &ctx(1 + k, k == 0, rem, 6)).expect("ok");
        assert_running(&step);
    }
    let cut = env.step(&sc, &ctx(4, false, 3, 6)).expect("ok");
    assert_eq!(cut.observation, vec![0.0]);
    assert!(
        cut.truncated && !cut.terminated,
        "cut segments do not terminate"
    );
    // u = 10 + 4 * 5 = 30 s, r_a = min(3, 4) - 1.5 * |3 - 4|.
    assert!((cut.reward - action_reward(3.0, 4.0)).abs() < TOL);

    // A grasp of 6 cut after 2 ticks adds G(2).
    spec.setting = 2;
    spec.max_ticks = 2;
    let mut env = spec.build().expect("valid spec");
    env.reset(0);
    let g = Action::Discrete(GRASP);
    assert_running(&env.step(&g, &ctx(0, true, 6, 6)).expect("ok"));
    let cut = env.step(&g, &ctx(1, false, 5, 6)).expect("ok");
    assert_eq!(cut.observation, vec![3.0]);
    assert!(cut.truncated && !cut.terminated);
    assert_eq!(cut.reward, 0.0);

    // A scatter that completes on the last allowed tick terminates (and is not truncated).
    spec.setting = 1;
    spec.max_ticks = 4;
    let mut env = spec.build().expect("valid spec");
    env.reset(0);
    segment(&mut env, GRASP, 1, 0);
    let steps = segment(&mut env, SCATTER, 3, 1);
    assert!(steps[2].terminated && !steps[2].truncated);
    assert!((steps[2].reward - time_reward(25.0) * 3.0).abs() < TOL);
}

#[test]
fn grasp_noise_has_the_configured_mean_and_variance_and_is_clipped() {
    let n = 20_000;
    let weights = |spec: &CraneSpec| -> Vec<f64> {
        let mut env = spec.build().expect("valid spec");
        (0..n)
            .map(|seed| {
                env.reset(seed);
                segment(&mut env, GRASP, 1, 0)[0].observation[0]
            })
            .collect()
    };
    let stats = |w: &[f64]| {
        let mean = w.iter().sum::<f64>() / w.len() as f64;
        let var = w.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (w.len() - 1) as f64;
        (mean, var)
    };
    let w = weights(&CraneSpec::setting(1));
    let (mean, var) = stats(&w);
    assert!((mean - 3.0).abs() < 0.03, "mean {mean}");
    assert!((var - 0.7).abs() < 0.04, "variance {var}");
    assert!(w.iter().all(|&x| x >= 0.0));

    // With G = 0 half the grasps are clipped to 0: E[max(0, eps)] = sd / sqrt(2 pi).
    let mut spec = CraneSpec::setting(1);
    spec.grasp_gain = Some(vec![0.0]);
    let w = weights(&spec);
    assert!(w.iter().all(|&x| x >= 0.0));
    let zeros = w.iter().filter(|&&x| x == 0.0).count() as f64 / n as f64;
    assert!((zeros - 0.5).abs() < 0.02, "fraction clipped {zeros}");
    let (mean, _) = stats(&w);
    let expected = 0.7f64.sqrt() / (2.0 * std::f64::consts::PI).sqrt();
    assert!((mean - expected).abs() < 0.02, "mean {mean} vs {expected}");
}

#[test]
fn same_seed_same_episode() {
    let spec = CraneSpec::setting(2);
    let mut env = spec.make().expect("valid spec");
    let rule = threshold_rule(1, 2.25);
    let a = run_rule(env.as_mut(), 42, 6, 1000, &rule).expect("runs");
    let b = run_rule(env.as_mut(), 42, 6, 1000, &rule).expect("runs");
    let mut fresh = spec.make().expect("valid spec");
    let c = run_rule(fresh.as_mut(), 42, 6, 1000, &rule).expect("runs");
    assert_eq!(a, b);
    assert_eq!(a, c);
    let differs = (43..53).any(|seed| {
        run_rule(env.as_mut(), seed, 6, 1000, &rule)
            .map(|r| {
                r.final_observation != a.final_observation || r.episode_return != a.episode_return
            })
            .unwrap_or(false)
    });
    assert!(differs);
}

#[test]
fn inconsistent_contexts_and_bad_actions_are_errors() {
    let mut env = CraneSpec::setting(1).make().expect("valid spec");
    let g = Action::Discrete(GRASP);
    env.reset(0);
    for action in [Action::Discrete(2), Action::Continuous(vec![0.0])] {
        let err = env
            .step(&action, &ctx(0, true, 1, 1))
            .expect_err("bad action");
        assert!(matches!(err, EnvError::BadAction { .. }), "{err}");
    }
    // No segment open and none started.
    assert!(env.step(&g, &ctx(0, false, 1, 1)).is_err());
    // A segment must start with remaining == segment_duration >= 1.
    assert!(env.step(&g, &ctx(0, true, 0, 0)).is_err());
    assert!(env.step(&g, &ctx(0, true, 2, 3)).is_err());
    env.step(&g, &ctx(0, true, 3, 3)).expect("ok");
    // Starting a new segment while one is open, skipping a tick, changing the action.
    assert!(env.step(&g, &ctx(1, true, 1, 1)).is_err());
    assert!(env.step(&g, &ctx(1, false, 1, 3)).is_err());
    assert!(env.step(&g, &ctx(1, false, 2, 4)).is_err());
    assert!(env
        .step(&Action::Discrete(SCATTER), &ctx(1, false, 2, 3))
        .is_err());
    // The right continuation still works.
    env.step(&g, &ctx(1, false, 2, 3)).expect("ok");
}

#[test]
fn spaces_and_ranges() {
    let env = CraneSpec::default().make().expect("valid spec");
    assert_eq!(env.observation_dim(), 1);
    assert_eq!(env.action_space(), ActionSpace::Discrete { n: 2 });
    assert_eq!(env.observation_range(), Some((vec![0.0], vec![8.0])));
}

fn bad_field(spec: &CraneSpec) -> String {
    match spec.make() {
        Err(EnvError::BadConfig { field, message }) => {
            assert!(!message.is_empty());
            field
        }
        Err(other) => panic!("expected BadConfig, got {other}"),
        Ok(_) => panic!("expected an error for {spec:?}"),
    }
}

/// A change that makes a spec invalid.
type Edit = fn(&mut CraneSpec);

#[test]
fn bad_config_fields_are_named() {
    let base = CraneSpec::setting(1);
    let cases: Vec<(&str, Edit)> = vec![
        ("setting", |s| s.setting = 3),
        ("grasp_gain", |s| s.grasp_gain = Some(vec![])),
        ("grasp_gain", |s| s.grasp_gain = Some(vec![1.0, f64::NAN])),
        ("grasp_gain", |s| s.grasp_gain = Some(vec![-1.0])),
        ("noise_variance", |s| s.noise_variance = -0.1),
        ("alpha", |s| s.alpha = f64::NAN),
        ("beta", |s| s.beta = -1.0),
        ("u_min", |s| s.u_min = f64::INFINITY),
        ("grasp_seconds", |s| s.grasp_seconds = -10.0),
        ("scatter_seconds", |s| s.scatter_seconds = f64::NAN),
        ("max_ticks", |s| s.max_ticks = 0),
    ];
    for (field, edit) in cases {
        let mut spec = base.clone();
        edit(&mut spec);
        assert_eq!(bad_field(&spec), field);
    }
    // Through a config: the typetag box, then make().
    let spec: Box<dyn EnvSpec> = toml::from_str("type = \"crane\"\nsetting = 5\n").expect("parses");
    match spec.make() {
        Err(EnvError::BadConfig { field, .. }) => assert_eq!(field, "setting"),
        other => panic!("expected BadConfig, got {:?}", other.map(|_| ())),
    }
    // Unknown fields are refused at parse time.
    let err = toml::from_str::<Box<dyn EnvSpec>>("type = \"crane\"\nsetting = 1\nalpah = 2.0\n")
        .expect_err("unknown field");
    assert!(err.to_string().contains("alpah"), "{err}");
}

#[test]
fn toml_round_trip() {
    let spec: Box<dyn EnvSpec> = toml::from_str("type = \"crane\"\nsetting = 2\n").expect("parses");
    assert!(spec.describe().contains("setting 2"), "{}", spec.describe());
    let text = toml::to_string(&spec).expect("serialises");
    assert!(text.contains("type = \"crane\""), "{text}");
    let back: Box<dyn EnvSpec> = toml::from_str(&text).expect("parses back");
    assert_eq!(back.describe(), spec.describe());

    let mut custom = CraneSpec::setting(1);
    custom.grasp_gain = Some(vec![1.0, 2.0, 4.0]);
    custom.noise_variance = 0.25;
    custom.alpha = 2.0;
    custom.beta = 0.01;
    custom.u_min = 40.0;
    custom.grasp_seconds = 8.0;
    custom.scatter_seconds = 4.0;
    custom.max_ticks = 80;
    let text = toml::to_string(&custom).expect("serialises");
    let back: CraneSpec = toml::from_str(&text).expect("parses back");
    assert_eq!(back, custom);
    let json =
        serde_json::to_string(&(Box::new(custom.clone()) as Box<dyn EnvSpec>)).expect("json");
    let back: Box<dyn EnvSpec> = serde_json::from_str(&json).expect("json back");
    assert_eq!(back.describe(), custom.describe());

    // Defaults are the paper's values.
    let minimal: CraneSpec = toml::from_str("").expect("all fields default");
    assert_eq!(minimal, CraneSpec::setting(1));
    assert_eq!(minimal.noise_variance, 0.7);
    assert_eq!(
        (minimal.alpha, minimal.beta, minimal.u_min),
        (1.5, 0.004, 30.0)
    );
    assert_eq!(
        (minimal.grasp_seconds, minimal.scatter_seconds),
        (10.0, 5.0)
    );
    assert_eq!(minimal.max_ticks, 60);
}

/// Cheap version of the reference figures of docs/tasks.md (see `examples/crane_reference.rs`;
/// 20,000 / 100,000-episode figures: 2.19, 1.71 (g = 1), 1.61 (g = 2), 0.30, 0.23).
#[test]
fn reference_figures_of_simple_rules() {
    let n = 4_000;
    let eval = |setting: u32, rule: &dyn Fn(&[f64]) -> (Action, u32)| {
        let mut env = CraneSpec::setting(setting).make().expect("valid spec");
        mean_return(env.as_mut(), 0..n, 6, 1_000, rule).expect("runs")
    };
    let close = |got: f64, want: f64, tol: f64, what: &str| {
        assert!(
            (got - want).abs() < tol,
            "{what}: E[R] = {got:.3}, expected about {want}"
        );
    };
    close(
        eval(1, &threshold_rule(1, 2.25)),
        2.19,
        0.06,
        "setting 1, g = 1",
    );
    close(
        eval(1, &threshold_rule(1, 0.5)),
        2.10,
        0.06,
        "setting 1, g = 1, single grasp",
    );
    close(
        eval(2, &threshold_rule(2, 0.5)),
        1.61,
        0.06,
        "setting 2, g = 2",
    );
    close(
        eval(2, &threshold_rule(1, 2.25)),
        1.71,
        0.06,
        "setting 2, g = 1, two grasps",
    );
    close(
        eval(1, &fixed_duration_rule(3, 1.75)),
        0.30,
        0.04,
        "setting 1, fixed d = 3",
    );
    close(
        eval(2, &fixed_duration_rule(2, 1.0)),
        0.235,
        0.04,
        "setting 2, fixed d = 2",
    );

    // Over a coarse grid, short grasps win in setting 1 and every fixed duration is far worse.
    let grid = [0.5, 1.0, 1.5, 2.0, 2.5, 3.0];
    let best = |setting: u32, g: u32, fixed: bool| {
        grid.iter()
            .map(|&th| {
                if fixed {
                    eval(setting, &fixed_duration_rule(g, th))
                } else {
                    eval(setting, &threshold_rule(g, th))
                }
            })
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let s1: Vec<f64> = (1..=4).map(|g| best(1, g, false)).collect();
    assert!(s1[0] > s1[1] && s1[1] > s1[2] && s1[2] > s1[3], "{s1:?}");
    for setting in [1, 2] {
        let fixed = (1..=4)
            .map(|d| best(setting, d, true))
            .fold(f64::NEG_INFINITY, f64::max);
        assert!(
            fixed < 0.35,
            "setting {setting}: best fixed duration {fixed}"
        );
        assert!(best(setting, 2, false) > 4.0 * fixed);
    }
}
