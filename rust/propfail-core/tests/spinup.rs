//! The three-lost spin-up controller on the simulation: its phases, and model flights that do
//! not depend on the batch they are flown in.

use propfail_core::control::spinup::{
    Assignment, Handover, Hold, SpinUpController, SpinUpLaw, SpinUpSettings, TailRule, N_FEATURES,
};
use propfail_core::control::{LqrDesign, LqrOptions};
use propfail_core::env::{BatchEnv, StartDistribution, TaskConfig, OBS_DIM};
use propfail_core::{LostSet, Vehicle};

fn vehicle() -> Vehicle {
    Vehicle { f_max: 7.6, ..Vehicle::paper() }
}

fn law(full_thrust_s: f64, coast_s: f64, q_weight: f64) -> SpinUpLaw {
    let mut weights = vec![0.0; N_FEATURES];
    weights[1] = q_weight;
    SpinUpLaw {
        full_thrust_s,
        coast_s,
        weights,
        hidden: 0,
        handover_rate_error: 6.0,
        handover_up: 0.97,
        handover_hold_s: 0.3,
        adapt: vec![],
        adapt_inertia: vec![],
        adapt_inertia_low: vec![],
        knots_s: vec![],
    }
}

fn population(laws: &[SpinUpLaw], each: usize) -> SpinUpController {
    let lost = LostSet::from_propellers(&[2, 3, 4]).unwrap();
    let v = vehicle();
    let design = LqrDesign::new(&v, lost, LqrOptions::paper(lost, 0.01).unwrap()).unwrap();
    let settings = SpinUpSettings {
        control_dt: 0.01,
        hold: Hold::Position,
        handover: Handover::Orbit,
        nominal_thrust_reading: 1.5,
        nominal_inertia_reading: f64::NAN,
    };
    SpinUpController::new(&v, design, laws, Assignment::Population { each }, settings, laws.len() * each).unwrap()
}

fn task(n: usize, seed: u64) -> BatchEnv {
    let cfg = TaskConfig {
        vehicle: vehicle(),
        lost: LostSet::from_propellers(&[2, 3, 4]).unwrap(),
        start: StartDistribution { height: 250.0, ..StartDistribution::default() },
        bounds: [100.0, 100.0, 300.0],
        max_episode_steps: 2000,
        ..TaskConfig::default()
    };
    BatchEnv::new(cfg, n, seed, None).unwrap()
}

#[test]
fn full_thrust_then_minimum_then_the_law_on_propeller_one() {
    let mut c = population(&[law(0.05, 0.03, 4.0)], 2);
    let mut env = task(2, 1);
    let mut o = vec![0f32; 2 * OBS_DIM];
    env.observe_into(&mut o);
    let mut a = vec![0f32; 8];
    for k in 0..20 {
        c.act(&o, &[], &mut a).unwrap();
        let want = if k < 5 {
            Some(1.0)
        } else if k < 8 {
            Some(-1.0)
        } else {
            None
        };
        for e in 0..2 {
            assert_eq!(&a[4 * e + 1..4 * e + 4], &[-1.0; 3]);
            match want {
                Some(w) => assert_eq!(a[4 * e], w),
                None => assert!(a[4 * e].abs() < 1.0),
            }
        }
        let a64: Vec<f64> = a.iter().map(|&x| x as f64).collect();
        env.step(&a64, propfail_core::env::Autoreset::Disabled).unwrap();
        env.observe_into(&mut o);
    }
}

#[test]
fn a_flight_is_the_same_alone_and_in_a_batch() {
    let laws = [law(0.3, 0.3, 4.0), law(0.25, 0.1, 2.0)];
    let tail = TailRule { steps: 200, max_vz: 0.5, max_vxy: 1.0 };
    let mut both = population(&laws, 1);
    let mut env = task(2, 5);
    let flown = both.fly(&mut env, 600, &tail).unwrap();
    for (i, l) in laws.iter().enumerate() {
        let mut alone = population(std::slice::from_ref(l), 1);
        let mut one = task(1, 5 + i as u64);
        let f = alone.fly(&mut one, 600, &tail).unwrap();
        assert_eq!(f.z_min[0].to_bits(), flown.z_min[i].to_bits());
        assert_eq!(
            (f.flown[0], f.terminated[0], f.settled[0]),
            (flown.flown[i], flown.terminated[i], flown.settled[i])
        );
        assert_eq!(f.vz_tail[0].to_bits(), flown.vz_tail[i].to_bits());
    }
    assert!(flown.z_min.iter().all(|z| *z < 0.0)); // the fall before the spin-up
}
