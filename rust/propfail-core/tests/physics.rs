//! Physics invariants of the Section II model and the batched simulator's determinism.

use propfail_core::dynamics::{
    angular_momentum_inertial, rotational_energy, Aero, Model, RigidBody, State, OMEGA, PROP, QUAT,
};
use propfail_core::env::{Autoreset, BatchEnv, StartDistribution, TaskConfig};
use propfail_core::integrator::rk4_step;
use propfail_core::{LostSet, Vehicle};

fn hover_state(v: &Vehicle) -> State {
    let mut x = State::zeros();
    x[2] = 5.0;
    x[QUAT] = 1.0;
    for i in 0..4 {
        x[PROP + i] = v.speed_for_force(i, v.weight() / 4.0);
    }
    x
}

fn speeds(x: &State) -> [f64; 4] {
    std::array::from_fn(|i| x[PROP + i])
}

#[test]
fn hover_on_four_propellers_is_an_equilibrium() {
    let m = Model::paper();
    let x = hover_state(&m.vehicle);
    let dx = m.derivative(&x, &speeds(&x));
    assert!(dx.norm() < 1e-12, "derivative at hover: {dx}");
    let mut y = x;
    for _ in 0..1000 {
        y = rk4_step(&m, &y, &speeds(&x), 1e-3);
    }
    assert!((y - x).norm() < 1e-10, "drift after 1 s: {}", (y - x).norm());
}

/// A tumbling, spinning state with propellers at unequal speeds (so omega_sum != 0).
fn tumbling(v: &Vehicle) -> State {
    let mut x = hover_state(v);
    x[OMEGA] = 3.0;
    x[OMEGA + 1] = -7.0;
    x[OMEGA + 2] = 20.0;
    x[PROP] = -900.0;
    x[PROP + 2] = -900.0;
    x[PROP + 1] = 400.0;
    x[PROP + 3] = 400.0;
    x
}

#[test]
fn torque_free_spin_conserves_angular_momentum_and_energy() {
    // gamma = 0 and kappa_tau = 0 with pairwise equal speeds: no external torque, but the
    // propellers still carry angular momentum (omega_sum != 0), exercising the gyroscopic term.
    let mut v = Vehicle::paper();
    v.gamma = 0.0;
    v.kappa_tau = 0.0;
    v.inertia_total = [3.0e-3, 3.6e-3, 5.5e-3]; // general diagonal inertia
    for rb in [RigidBody::Exact, RigidBody::Paper] {
        let m = Model::new(v.clone(), Aero::default(), rb);
        let x0 = tumbling(&v);
        let (h0, e0) = (angular_momentum_inertial(&m, &x0), rotational_energy(&m, &x0));
        let mut x = x0;
        for _ in 0..2000 {
            x = rk4_step(&m, &x, &speeds(&x0), 5e-4);
        }
        let (h1, e1) = (angular_momentum_inertial(&m, &x), rotational_energy(&m, &x));
        assert!(((e1 - e0) / e0).abs() < 1e-9, "{rb:?}: energy {e0} -> {e1}");
        // The paper's (12)-(14) put I^B on the left but I^T in the coupling: only the exact form
        // conserves the inertial angular momentum.
        if rb == RigidBody::Exact {
            assert!((h1 - h0).norm() / h0.norm() < 1e-9, "momentum {h0} -> {h1}");
        }
    }
}

#[test]
fn rk4_error_falls_sixteenfold_when_the_step_halves() {
    let m = Model::paper();
    let x0 = tumbling(&m.vehicle);
    let cmd = [-800.0, 500.0, -700.0, 0.0]; // motors moving, so the lag dynamics are exercised
    let run = |dt: f64| {
        let n = (0.2 / dt).round() as usize;
        let mut x = x0;
        for _ in 0..n {
            x = rk4_step(&m, &x, &cmd, dt);
        }
        x
    };
    let reference = run(0.2 / 12800.0);
    let errs: Vec<f64> = [0.004, 0.002, 0.001].iter().map(|&dt| (run(dt) - reference).norm()).collect();
    for w in errs.windows(2) {
        let ratio = w[0] / w[1];
        assert!((13.0..19.5).contains(&ratio), "error ratio {ratio} (errors {errs:?})");
    }
}

fn cfg(lost: LostSet) -> TaskConfig {
    TaskConfig {
        lost,
        start: StartDistribution {
            height: 100.0,
            tilt_max: 0.1,
            rate_max: 0.5,
            vel_max: 0.5,
            random_yaw: true,
            mass_scale: [0.95, 1.05],
            inertia_scale: [0.95, 1.05],
            ..StartDistribution::default()
        },
        bounds: [1e3; 3],
        ..TaskConfig::default()
    }
}

#[test]
fn a_failed_propeller_contributes_nothing() {
    let run = |a4: f64| {
        let mut env = BatchEnv::new(cfg(LostSet::PAPER_ONE), 1, 7, None).unwrap();
        for k in 0..100 {
            let a = [0.3 * (k as f64 * 0.1).sin(), 0.1, -0.2, a4];
            env.step(&a, Autoreset::Disabled).unwrap();
        }
        env.slots()[0].x
    };
    let (lo, hi) = (run(-1.0), run(1.0));
    assert_eq!(lo, hi);
    assert_eq!(lo[PROP + 3], 0.0);
}

#[test]
fn quaternion_stays_unit() {
    let mut env = BatchEnv::new(cfg(LostSet::PAPER_THREE), 4, 3, None).unwrap();
    for _ in 0..500 {
        env.step(&[1.0; 16], Autoreset::NextStep).unwrap();
    }
    for s in env.slots() {
        let n: f64 = (0..4).map(|i| s.x[QUAT + i].powi(2)).sum::<f64>().sqrt();
        assert!((n - 1.0).abs() < 1e-12, "|q| = {n}");
    }
}

/// Runs a batch with pseudo-random actions and returns every env's final state.
fn trajectory(n: usize, threads: Option<usize>) -> Vec<State> {
    let mut env = BatchEnv::new(cfg(LostSet::PAPER_ONE), n, 11, threads).unwrap();
    let mut a = vec![0.0; 4 * n];
    for k in 0..150 {
        for (j, v) in a.iter_mut().enumerate() {
            *v = ((k * 31 + (j % 4) * 7 + (j / 4) * 13) as f64 * 0.37).sin();
        }
        env.step(&a, Autoreset::NextStep).unwrap();
    }
    env.slots().iter().map(|s| s.x).collect()
}

#[test]
fn results_do_not_depend_on_thread_count_or_batch_size() {
    let one = trajectory(200, Some(1));
    let two = trajectory(200, Some(2));
    let three = trajectory(200, Some(3));
    assert_eq!(one, two);
    assert_eq!(one, three);
    // Env i of a small batch equals env i of a large (parallel) one.
    let small = trajectory(5, None);
    assert_eq!(&small[..], &one[..5]);
}

#[test]
fn bad_actions_leave_the_state_unchanged() {
    let mut env = BatchEnv::new(cfg(LostSet::PAPER_TWO), 2, 1, None).unwrap();
    let before: Vec<State> = env.slots().iter().map(|s| s.x).collect();
    let mut a = [0.0; 8];
    a[5] = f64::NAN;
    let err = env.step(&a, Autoreset::NextStep).unwrap_err();
    assert_eq!(err.field, "action");
    assert!(env.step(&[0.0; 4], Autoreset::NextStep).is_err());
    let after: Vec<State> = env.slots().iter().map(|s| s.x).collect();
    assert_eq!(before, after);
}

#[test]
fn invalid_configs_name_the_field() {
    let c = TaskConfig { physics_dt: 0.003, ..TaskConfig::default() };
    assert_eq!(BatchEnv::new(c, 1, 0, None).err().unwrap().field, "physics_dt");
    let mut c = TaskConfig::default();
    c.vehicle.f_max = 0.1;
    assert_eq!(BatchEnv::new(c, 1, 0, None).err().unwrap().field, "f_min");
    assert_eq!(BatchEnv::new(TaskConfig::default(), 0, 0, None).err().unwrap().field, "num_envs");
}
