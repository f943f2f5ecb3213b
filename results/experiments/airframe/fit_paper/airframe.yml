# The paper's vehicle: Mueller & D'Andrea, ICRA 2014, Section V-A (docs/errata.md, erratum 1:
# the propeller inertia is in kg m^2). The "+" layout of the paper's Fig. 2.
format: 1
name: Mueller & D'Andrea 2014 (Section V-A)
source: "M. W. Mueller and R. D'Andrea, Stability and control of a quadrocopter despite the complete loss of one, two, or three propellers, ICRA 2014, Section V-A"
mass: {value: 0.5, unit: kg, source: "Section V-A"}
inertia: {value: [3.2e-3, 3.2e-3, 5.5e-3], unit: kg m^2, source: "Section V-A, I^T (body and propellers)"}
rotors:
  unit: m
  source: "Section V-A: l = 0.17 m; Fig. 2 numbering, propellers 1 and 3 spin with negative speed"
  positions: [[0.17, 0.0], [0.0, 0.17], [-0.17, 0.0], [0.0, -0.17]]
  spin: [1, -1, 1, -1]
thrust_coefficient: {value: 6.41e-6, unit: N s^2/rad^2, source: "Section V-A, kappa_f"}
kappa_tau: {value: 0.0169, unit: m, source: "Section V-A"}
thrust_min: {value: 0.2, unit: N, source: "Section V-A, (43)"}
thrust_max: {value: 3.8, unit: N, source: "Section V-A, (43)"}
motor_time_constant: {value: 0.015, unit: s, source: "Section V-C, sigma_mot"}
propeller_inertia: {value: [0.0, 1.5e-5], unit: kg m^2, source: "Section V-A, I^P (erratum 1: kg m^2)"}
yaw_drag: {value: 2.75e-3, unit: N m s/rad, source: "Section V-A, gamma"}
gravity: {value: 9.81, unit: m/s^2, source: "Section V-A"}
