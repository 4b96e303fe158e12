//! The tasks pass gpstps's environment checker, and their dynamics match closed forms.

use field_tasks::fishery::FisherySpec;
use field_tasks::lander::LanderSpec;
use gpstps::core::check::{check_env, EnvCheckOptions};
use gpstps::prelude::*;

fn ctx(tick: usize, starts_segment: bool) -> TickContext {
    TickContext {
        tick,
        starts_segment,
        remaining: 1,
        segment_duration: 1,
    }
}

#[test]
fn the_tasks_pass_the_environment_checker() {
    let options = EnvCheckOptions {
        max_duration: 8,
        ..EnvCheckOptions::default()
    };
    let fishery = check_env(&FisherySpec::default(), &options);
    assert!(fishery.is_ok(), "{fishery}");
    let lander = check_env(&LanderSpec::default(), &options);
    assert!(lander.is_ok(), "{lander}");
}

#[test]
fn a_constant_effort_settles_the_stock_where_the_closed_form_says() {
    let spec = FisherySpec {
        shock_std: 0.0,
        survey_std: 0.0,
        survey_probability: 1.0,
        start_low: 0.4,
        start_high: 0.4,
        max_ticks: 400,
        ..FisherySpec::default()
    };
    let (r, e) = (spec.growth_rate, spec.light_effort);
    let settled = (1.0 + r - 1.0 / (1.0 - e)) / (r * (1.0 - e));
    let mut env = spec.make().unwrap();
    let mut observation = env.reset(3);
    assert_eq!(
        observation,
        vec![0.4, 0.0],
        "a noiseless survey reads the stock"
    );
    let mut stock = 0.4;
    let mut total = 0.0;
    for tick in 0..400 {
        let step = env
            .step(&Action::Discrete(1), &ctx(tick, tick % 10 == 0))
            .unwrap();
        let expected = e * stock
            - if tick % 10 == 0 {
                spec.decision_cost
            } else {
                0.0
            };
        assert!((step.reward - expected).abs() < 1e-12, "tick {tick}");
        total += step.reward;
        stock = spec.grown(stock, e);
        observation = step.observation;
        assert!((observation[0] - stock).abs() < 1e-12, "tick {tick}");
    }
    assert!(
        (observation[0] - settled).abs() < 1e-9,
        "{} against {settled}",
        observation[0]
    );
    assert!((observation[1] - 1.0).abs() < 1e-12);
    assert!(total > 0.0);
}

#[test]
fn heavy_fishing_collapses_the_stock_and_ends_the_episode() {
    let spec = FisherySpec {
        shock_std: 0.0,
        start_low: 1.0,
        start_high: 1.0,
        ..FisherySpec::default()
    };
    let mut env = spec.make().unwrap();
    env.reset(0);
    let mut stock = 1.0;
    for tick in 0..spec.max_ticks {
        let step = env.step(&Action::Discrete(2), &ctx(tick, false)).unwrap();
        stock = spec.grown(stock, spec.heavy_effort);
        if step.terminated {
            assert!(stock < spec.collapse, "ended at stock {stock}");
            assert!(!step.truncated);
            return;
        }
        assert!(
            stock >= spec.collapse,
            "tick {tick}: stock {stock} not ended"
        );
    }
    panic!(
        "heavy effort did not collapse the stock in {} ticks",
        spec.max_ticks
    );
}

/// A lander with exact instruments (speed read to a millionth of a m/s) starting at `h0`
/// and `v0`.
fn exact_lander(h0: f64, v0: f64) -> LanderSpec {
    LanderSpec {
        start_altitude_low: h0,
        start_altitude_high: h0,
        start_speed_low: v0,
        start_speed_high: v0,
        altimeter_std: 0.0,
        altimeter_step: 1e-6,
        speed_std: 0.0,
        speed_step: 1e-6,
        ..LanderSpec::default()
    }
}

#[test]
fn a_free_fall_crashes_at_the_speed_of_the_closed_form() {
    let (h0, v0) = (80.0, -3.0);
    let spec = exact_lander(h0, v0);
    let impact = (v0 * v0 + 2.0 * spec.gravity * h0).sqrt();
    let mut env = spec.make().unwrap();
    env.reset(7);
    let mut decisions = 0.0;
    for tick in 0..spec.max_ticks {
        let decide = tick % 4 == 0;
        decisions += if decide { 1.0 } else { 0.0 };
        let step = env.step(&Action::Discrete(0), &ctx(tick, decide)).unwrap();
        if step.terminated {
            let expected = -impact - decisions * spec.decision_cost;
            assert!(
                (step.reward - expected).abs() < 1e-9,
                "{} against {expected}",
                step.reward
            );
            // The motion's own time of fall: h0 + v0 t - g t^2 / 2 = 0.
            let g = spec.gravity;
            let fall = (v0 + (v0 * v0 + 2.0 * g * h0).sqrt()) / g;
            assert_eq!(tick, (fall / spec.dt).ceil() as usize - 1);
            return;
        }
        assert_eq!(step.reward, 0.0, "tick {tick}: a reward before the end");
    }
    panic!("the free fall never touched down");
}

#[test]
fn the_engine_stops_when_the_fuel_is_spent() {
    let spec = LanderSpec {
        fuel: 2.0,
        ..exact_lander(50.0, 0.0)
    };
    let mut env = spec.make().unwrap();
    let mut speed = env.reset(0)[1];
    let burn_ticks = (spec.fuel / spec.dt) as usize;
    for tick in 0..burn_ticks + 3 {
        let observation = env
            .step(&Action::Discrete(1), &ctx(tick, false))
            .unwrap()
            .observation;
        let a = if tick < burn_ticks {
            spec.thrust - spec.gravity
        } else {
            -spec.gravity
        };
        assert!(
            (observation[1] - speed - a * spec.dt).abs() < 1e-5,
            "tick {tick}"
        );
        speed = observation[1];
    }
}

#[test]
fn a_soft_touchdown_lands_and_pays_for_its_fuel_and_decisions() {
    // Coasting from a standstill at 0.1 m touches down within the first tick, at
    // sqrt(2 g 0.1) = 0.57 m/s: a landing.
    let spec = exact_lander(0.1, 0.0);
    let mut env = spec.make().unwrap();
    env.reset(0);
    let step = env.step(&Action::Discrete(0), &ctx(0, true)).unwrap();
    assert!(step.terminated);
    let expected = spec.landing_reward - spec.decision_cost;
    assert!((step.reward - expected).abs() < 1e-12, "{}", step.reward);
    assert_eq!(
        spec.touchdown_reward(spec.safe_speed + 0.5),
        -(spec.safe_speed + 0.5)
    );
}

#[test]
fn bad_settings_name_their_field() {
    let error = |spec: &dyn EnvSpec| spec.make().err().expect("refused").to_string();
    let fishery = FisherySpec {
        survey_probability: 1.5,
        ..FisherySpec::default()
    };
    assert!(
        error(&fishery).contains("survey_probability"),
        "{}",
        error(&fishery)
    );
    let lander = LanderSpec {
        dt: 0.0,
        ..LanderSpec::default()
    };
    assert!(error(&lander).contains("dt"), "{}", error(&lander));
    let lander = LanderSpec {
        start_speed_low: 1.0,
        start_speed_high: -1.0,
        ..LanderSpec::default()
    };
    assert!(
        error(&lander).contains("start_speed_high"),
        "{}",
        error(&lander)
    );
}
