//! Confidence-aware control: a learner that knows nothing far from its data hands over
//! to the prior with the blend on, and predicts ~0 with it off; weights stay in [0, 1];
//! bad blend settings are refused with the key named.
#![allow(clippy::needless_range_loop)]

use invdyn_controller::*;
use invdyn_dynamics::edit::ReducedTool;
use invdyn_dynamics::{Model, Workspace, inverse_dynamics};

/// A learner stand-in that knows `value` with certainty where `|x_0| < 1` and nothing
/// (0, infinite uncertainty) elsewhere.
struct Local {
    n: usize,
    value: f64,
}

impl InverseModel for Local {
    fn name(&self) -> &'static str {
        "local"
    }
    fn input_dim(&self) -> usize {
        3 * self.n
    }
    fn output_dim(&self) -> usize {
        self.n
    }
    fn predict(&mut self, x: &[f64], y: &mut [f64]) -> Result<()> {
        y.fill(if x[0].abs() < 1.0 { self.value } else { 0.0 });
        Ok(())
    }
    fn reports_uncertainty(&self) -> bool {
        true
    }
    fn predict_with_uncertainty(
        &mut self,
        x: &[f64],
        y: &mut [f64],
        std: &mut [f64],
    ) -> Result<bool> {
        self.predict(x, y)?;
        std.fill(if x[0].abs() < 1.0 { 0.0 } else { f64::INFINITY });
        Ok(true)
    }
}

/// A constant prior.
struct Constant(usize, f64);

impl InverseModel for Constant {
    fn name(&self) -> &'static str {
        "constant"
    }
    fn input_dim(&self) -> usize {
        3 * self.0
    }
    fn output_dim(&self) -> usize {
        self.0
    }
    fn predict(&mut self, _x: &[f64], y: &mut [f64]) -> Result<()> {
        y.fill(self.1);
        Ok(())
    }
}

fn config(n: usize, blend: Option<Blend>) -> ControllerConfig {
    ControllerConfig {
        period_s: 1e-3,
        gains: Gains {
            kp: vec![100.0; n],
            kd: vec![10.0; n],
        },
        fallback_gains: None,
        limits: vec![1e4; n],
        max_model_output: None,
        schedule: Schedule {
            learn: false,
            blend,
            ..Schedule::default()
        },
    }
}

/// One tick with no tracking error at `x = [q, qd, qdd]`: the command is the model term.
fn command(ctl: &mut Controller, x: &[f64]) -> Vec<f64> {
    let n = x.len() / 3;
    let (q, qd, qdd) = (&x[..n], &x[n..2 * n], &x[2 * n..]);
    let mut u = vec![0.0; n];
    ctl.tick(Reference { q, qd, qdd }, Measured { q, qd, qdd }, &mut u)
        .unwrap();
    u
}

#[test]
fn where_the_learner_knows_nothing_the_prior_takes_over() {
    let blend = Blend {
        scale: vec![0.5; 2],
    };
    for computed_torque in [false, true] {
        let make = |b: Option<Blend>| {
            let m = Box::new(Local { n: 2, value: 3.0 });
            let law = if computed_torque {
                Law::ComputedTorque(m)
            } else {
                Law::Feedforward(m)
            };
            Controller::new(
                config(2, b),
                law,
                Some(Box::new(Constant(2, 7.0))),
                Box::new(WallClock::default()),
            )
            .unwrap()
        };
        let (mut off, mut on) = (make(None), make(Some(blend.clone())));
        let near = [0.5, 0.0, 0.0, 0.0, 0.0, 0.0];
        let far = [2.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        // Near the data both give the learner's torque.
        assert_eq!(command(&mut off, &near), vec![3.0; 2]);
        assert_eq!(command(&mut on, &near), vec![3.0; 2]);
        // Far from it: 0 without the blend (feedback alone), the prior's with it.
        assert_eq!(command(&mut off, &far), vec![0.0; 2]);
        assert_eq!(command(&mut on, &far), vec![7.0; 2]);
        let c = *on.counters();
        assert_eq!((c.blended_ticks, c.prior_dominated_ticks), (2, 1));
        assert_eq!(c.mean_blend_weight(), Some(0.5));
        assert_eq!(c.fallbacks, 0);
        let r = on.report();
        assert_eq!((r.blended_ticks, r.mean_blend_weight), (2, Some(0.5)));
        assert_eq!(off.counters().blended_ticks, 0);
        assert_eq!(off.report().mean_blend_weight, None);
    }
}

#[test]
fn weights_are_in_the_unit_interval_and_fall_with_the_uncertainty() {
    let b = Blend {
        scale: vec![2.0, 0.1],
    };
    assert_eq!(b.weight(0, 0.0), 1.0);
    assert_eq!(b.weight(0, 2.0), 0.5);
    assert_eq!(b.weight(1, 0.1), 0.5);
    assert_eq!(b.weight(0, f64::INFINITY), 0.0);
    assert_eq!(b.weight(0, f64::NAN), 0.0);
    assert_eq!(b.weight(0, -1.0), 0.0);
    assert_eq!(b.weight(0, 1e200), 0.0);
    let mut last = 1.0;
    for k in 0..200 {
        let std = 1e-4 * 1.1f64.powi(k);
        let w = b.weight(0, std);
        assert!((0.0..=1.0).contains(&w) && w <= last, "std {std}: {w}");
        // s^2 / (s^2 + std^2)
        assert!((w - 4.0 / (4.0 + std * std)).abs() < 1e-12);
        last = w;
    }
}

#[test]
fn bad_blend_settings_are_refused() {
    let local = || Box::new(Local { n: 2, value: 1.0 });
    let prior = || -> Option<Box<dyn InverseModel>> { Some(Box::new(Constant(2, 0.0))) };
    let err = |b: Blend, law: Law, fb: Option<Box<dyn InverseModel>>| {
        Controller::new(config(2, Some(b)), law, fb, Box::new(WallClock::default()))
            .unwrap_err()
            .to_string()
    };
    let ok = Blend {
        scale: vec![1.0; 2],
    };
    for (scale, needle) in [
        (vec![1.0], "schedule.blend.scale"),
        (vec![1.0, 0.0], "schedule.blend.scale[1]"),
        (vec![-1.0, 1.0], "schedule.blend.scale[0]"),
        (vec![f64::NAN, 1.0], "schedule.blend.scale[0]"),
        (vec![1.0, f64::INFINITY], "schedule.blend.scale[1]"),
    ] {
        let e = err(Blend { scale }, Law::Feedforward(local()), prior());
        assert!(e.contains(needle), "`{e}` lacks `{needle}`");
    }
    let e = err(ok.clone(), Law::Feedforward(local()), None);
    assert!(
        e.contains("schedule.blend") && e.contains("fallback"),
        "{e}"
    );
    let e = err(ok.clone(), Law::Pd, prior());
    assert!(e.contains("feedforward or computed-torque"), "{e}");
    let e = err(
        ok.clone(),
        Law::Feedforward(Box::new(Constant(2, 1.0))),
        prior(),
    );
    assert!(
        e.contains("`constant` does not report its uncertainty"),
        "{e}"
    );
}

fn two_link() -> Model {
    Model::load("puma560")
        .unwrap()
        .reduced(2, &[0.0; 4], ReducedTool::Original)
        .unwrap()
}

fn torque(model: &Model, x: &[f64]) -> Vec<f64> {
    let mut ws = Workspace::new(model);
    let mut t = vec![0.0; 2];
    inverse_dynamics(model, &mut ws, &x[..2], &x[2..4], &x[4..], &mut t).unwrap();
    t
}

/// Training inputs about `x0`: small sinusoids in every coordinate.
fn near(x0: &[f64], k: usize) -> Vec<f64> {
    (0..x0.len())
        .map(|i| x0[i] + 0.05 * ((k as f64) * 0.01 * (1.0 + 0.3 * i as f64)).sin())
        .collect()
}

#[test]
fn lwpr_and_sogp_far_from_their_data_give_the_prior_with_the_blend() {
    let model = two_link();
    let x0 = [0.3, 0.5, 0.2, -0.1, 0.5, 0.3];
    let far = [4.3, -3.5, 4.2, -4.1, 4.5, -3.7];
    let rbd = || Box::new(RbdModel::new(model.clone(), Output::Torque).unwrap());
    // LWPR without a prior, trained about x0.
    let mut lwpr = invdyn_lwpr::Lwpr::new(invdyn_lwpr::LwprConfig::default(), 6, 2).unwrap();
    // SOGP without a prior mean, trained on the same data; outputs scaled to the
    // torques' size, so that its prior standard deviation far from the data is 50 and
    // 20 N m.
    let mut sogp = invdyn_sogp::Sogp::new(
        invdyn_sogp::GpConfig {
            capacity: Some(20),
            optimise: false,
            norm_out: Some(vec![50.0, 20.0]),
            ..Default::default()
        },
        6,
        2,
    )
    .unwrap();
    for k in 0..3000 {
        let x = near(&x0, k);
        let y = torque(&model, &x);
        lwpr.update(&x, &y).unwrap();
        if k % 10 == 0 {
            sogp.update(&x, &y).unwrap();
        }
    }
    type Make = Box<dyn Fn() -> Box<dyn InverseModel>>;
    let learners: Vec<(&str, Make)> = vec![
        (
            "lwpr",
            Box::new({
                let l = lwpr.clone();
                move || Box::new(LwprModel::new(l.clone()))
            }),
        ),
        (
            "sogp",
            Box::new({
                let s = sogp.clone();
                move || Box::new(SogpModel::new(s.clone()))
            }),
        ),
    ];
    let t_far = torque(&model, &far);
    let t_near = torque(&model, &x0);
    for (name, make) in &learners {
        // The premise: far from the data the learner alone predicts ~0, and knows it.
        let mut m = make();
        let (mut y, mut std) = (vec![0.0; 2], vec![0.0; 2]);
        assert!(m.predict_with_uncertainty(&far, &mut y, &mut std).unwrap());
        assert!(y.iter().all(|v| v.abs() < 1e-3), "{name}: {y:?}");
        let mut near_y = vec![0.0; 2];
        let mut near_std = vec![0.0; 2];
        m.predict_with_uncertainty(&x0, &mut near_y, &mut near_std)
            .unwrap();
        for j in 0..2 {
            assert!(near_std[j] < std[j], "{name}: {near_std:?} vs {std:?}");
            // It has learned the torque near its data.
            assert!(
                (near_y[j] - t_near[j]).abs() < 0.05 * (1.0 + t_near[j].abs()),
                "{name} joint {j}: {} vs {}",
                near_y[j],
                t_near[j]
            );
        }
        // Equal weight at 5 % of the SOGP's prior standard deviation (its std near the
        // data is about 2 %; LWPR's is infinite far away and ~0.05-0.2 N m near).
        let scale = vec![2.5, 1.0];
        let make_ctl = |b: Option<Blend>| {
            Controller::new(
                config(2, b),
                Law::Feedforward(make()),
                Some(rbd()),
                Box::new(WallClock::default()),
            )
            .unwrap()
        };
        let mut off = make_ctl(None);
        let mut on = make_ctl(Some(Blend { scale }));
        let u_off = command(&mut off, &far);
        let u_on = command(&mut on, &far);
        assert!(u_off.iter().all(|v| v.abs() < 1e-3), "{name}: {u_off:?}");
        for j in 0..2 {
            assert!(
                (u_on[j] - t_far[j]).abs() < 1e-2 * (1.0 + t_far[j].abs()),
                "{name} joint {j}: blended {} vs prior {}",
                u_on[j],
                t_far[j]
            );
        }
        let w_far = on.counters().mean_blend_weight().unwrap();
        // Near the data the learner keeps (most of) its weight.
        let u_near = command(&mut on, &x0);
        let c = *on.counters();
        let w_near = 2.0 * c.mean_blend_weight().unwrap() - w_far;
        assert!(w_far < 0.01 && w_near > 0.5, "{name}: {w_far} {w_near}");
        for j in 0..2 {
            assert!(
                (u_near[j] - t_near[j]).abs() < 0.05 * (1.0 + t_near[j].abs()),
                "{name} joint {j}: {} vs {}",
                u_near[j],
                t_near[j]
            );
        }
    }
}
