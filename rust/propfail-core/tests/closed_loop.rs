//! The paper's controller on the nonlinear simulation: each case holds position.

use propfail_core::control::{LqrController, LqrDesign, LqrOptions};
use propfail_core::env::{Autoreset, BatchEnv, PeriodicStart, StartDistribution, StartMode, TaskConfig, OBS_DIM};
use propfail_core::{analysis, LostSet, Vehicle};

/// Flies `seconds` at 100 Hz; returns (terminated, final position error, lowest height,
/// time the spin-up handed over).
fn fly(
    vehicle: Vehicle,
    lost: LostSet,
    mode: StartMode,
    offset: [f64; 3],
    seconds: f64,
) -> (bool, f64, f64, Option<f64>) {
    let cfg = TaskConfig {
        vehicle: vehicle.clone(),
        lost,
        start: StartDistribution { mode, height: 20.0, offset, ..StartDistribution::default() },
        bounds: [50.0; 3],
        max_episode_steps: 100_000,
        ..TaskConfig::default()
    };
    let mut env = BatchEnv::new(cfg, 1, 0, None).unwrap();
    let design = LqrDesign::new(&vehicle, lost, LqrOptions::paper(lost, 0.01).unwrap()).unwrap();
    let mut ctrl = LqrController::new(design, 1).unwrap();
    let mut obs = vec![0f32; OBS_DIM];
    env.observe_into(&mut obs);
    let mut actions = vec![0.0; 4];
    let (mut min_z, mut handover) = (f64::INFINITY, None);
    for k in 0..(seconds * 100.0) as usize {
        ctrl.act(&obs, &mut actions);
        if handover.is_none() && !ctrl.states()[0].spin_up {
            handover = Some(k as f64 * 0.01);
        }
        let out = env.step(&actions, Autoreset::Disabled).unwrap()[0];
        obs.copy_from_slice(&out.obs);
        min_z = min_z.min(env.slots()[0].x[2]);
        if out.result.terminated {
            return (true, f64::NAN, min_z, handover);
        }
    }
    let e = (obs[0] as f64).hypot(obs[1] as f64).hypot(obs[2] as f64);
    (false, e, min_z, handover)
}

fn periodic(v: &Vehicle, lost: LostSet) -> StartMode {
    let rho = (lost.count() == 1).then_some(analysis::PAPER_RHO);
    let s = analysis::periodic_solution(v, lost, rho).unwrap();
    StartMode::Periodic(PeriodicStart {
        omega_body: s.omega_body,
        primary_axis: s.primary_axis,
        propeller_speeds: s.propeller_speeds,
    })
}

#[test]
fn one_lost_spins_up_from_hover_and_holds_position() {
    let (crashed, e, min_z, handover) = fly(Vehicle::paper(), LostSet::PAPER_ONE, StartMode::Hover, [0.0; 3], 15.0);
    assert!(!crashed);
    // Measured: handover 0.45 s, 0.42 m lost, final error ~1 cm.
    assert!(handover.unwrap() < 1.0, "handover at {handover:?}");
    assert!(20.0 - min_z < 1.0, "lost {} m", 20.0 - min_z);
    assert!(e < 0.1, "final error {e} m");
}

#[test]
fn two_lost_recovers_from_hover() {
    let (crashed, e, min_z, _) = fly(Vehicle::paper(), LostSet::PAPER_TWO, StartMode::Hover, [0.0; 3], 15.0);
    assert!(!crashed);
    assert!(20.0 - min_z < 0.2, "lost {} m", 20.0 - min_z); // measured 0.04 m
    assert!(e < 0.05, "final error {e} m");
}

#[test]
fn three_lost_converges_from_the_periodic_solution_with_offsets() {
    let mut v = Vehicle::paper();
    v.f_max = 7.6;
    let lost = LostSet::PAPER_THREE;
    let (crashed, e, _, _) = fly(v.clone(), lost, periodic(&v, lost), [1.0, 0.0, 1.0], 20.0);
    assert!(!crashed);
    assert!(e < 0.1, "final error {e} m"); // measured ~1-3 cm
}

#[test]
fn three_lost_from_hover_is_beyond_the_lqr() {
    // The paper (V-F): bringing the vehicle from a stationary state to the periodic solution is
    // non-trivial; the linear controller alone does not manage it.
    let mut v = Vehicle::paper();
    v.f_max = 7.6;
    let (crashed, e, _, _) = fly(v, LostSet::PAPER_THREE, StartMode::Hover, [0.0; 3], 20.0);
    assert!(crashed || e > 5.0, "unexpectedly recovered (error {e} m)");
}

/// Final height error (m) of the two-lost hover when the simulated vehicle is 10 % heavier
/// than the one the controller was designed for.
fn heavy_two_lost_height_error(integral_gain: f64) -> f64 {
    let design_vehicle = Vehicle::paper();
    let lost = LostSet::PAPER_TWO;
    let cfg = TaskConfig {
        vehicle: design_vehicle.clone(),
        lost,
        start: StartDistribution { height: 20.0, mass_scale: [1.1, 1.1], ..StartDistribution::default() },
        bounds: [50.0; 3],
        max_episode_steps: 100_000,
        ..TaskConfig::default()
    };
    let mut env = BatchEnv::new(cfg, 1, 0, None).unwrap();
    let options = LqrOptions { integral_gain, ..LqrOptions::paper(lost, 0.01).unwrap() };
    let mut ctrl = LqrController::new(LqrDesign::new(&design_vehicle, lost, options).unwrap(), 1).unwrap();
    let mut obs = vec![0f32; OBS_DIM];
    env.observe_into(&mut obs);
    let mut actions = vec![0.0; 4];
    for _ in 0..4000 {
        ctrl.act(&obs, &mut actions);
        let out = env.step(&actions, Autoreset::Disabled).unwrap()[0];
        assert!(!out.result.terminated);
        obs.copy_from_slice(&out.obs);
    }
    obs[2] as f64
}

#[test]
fn integral_action_removes_the_mass_error_offset() {
    // PD: a steady offset of -delta g / omega_n^2 ~ -0.9 m; with integral action it vanishes.
    let pd = heavy_two_lost_height_error(0.0);
    let pid = heavy_two_lost_height_error(0.4);
    assert!(pd < -0.6, "PD offset {pd} m");
    assert!(pid.abs() < 0.05, "PID offset {pid} m");
}
