# AscTec Hummingbird: rotorpy's hummingbird_params.py (Folk et al.). An "x" layout in rotorpy's
# frame; its I_xx and I_yy differ by 0.8 %, a product of inertia of 1.5e-5 kg m^2 once turned
# onto the rotors, which the reader drops (0.4 % of I_xx).
format: 1
name: AscTec Hummingbird (rotorpy)
source: "rotorpy (S. Folk et al., RotorPy, 2023), rotorpy/vehicles/hummingbird_params.py, after the identifications it cites"
mass: {value: 0.5, unit: kg, source: "rotorpy hummingbird_params.py: mass"}
inertia: {value: [3.65e-3, 3.68e-3, 7.03e-3], unit: kg m^2, source: "rotorpy hummingbird_params.py: Ixx, Iyy, Izz"}
rotors:
  unit: m
  source: "rotorpy hummingbird_params.py: rotor_pos (arm 0.17 m at 45 deg), rotor_directions (1, -1, 1, -1)"
  positions: [[0.120208, 0.120208], [0.120208, -0.120208], [-0.120208, -0.120208], [-0.120208, 0.120208]]
  spin: [1, -1, 1, -1]
thrust_coefficient: {value: 5.57e-6, unit: N s^2/rad^2, source: "rotorpy hummingbird_params.py: k_eta"}
torque_coefficient: {value: 1.36e-7, unit: N m s^2/rad^2, source: "rotorpy hummingbird_params.py: k_m"}
rotor_speed_max: {value: 1500.0, unit: rad/s, source: "rotorpy hummingbird_params.py: rotor_speed_max"}
thrust_min: {value: 0.0, unit: N, source: "rotorpy hummingbird_params.py: rotor_speed_min 0"}
motor_time_constant: {value: 0.005, unit: s, source: "rotorpy hummingbird_params.py: tau_m"}
propeller_inertia: {value: [0.0, 0.0], unit: kg m^2, source: "not given: taken as 0"}
yaw_drag: {value: 2.75e-3, unit: N m s/rad, source: "not in rotorpy; the paper's gamma (Mueller & D'Andrea 2014, Section V-A), identified on a vehicle of this class (a Hummingbird of the same mass and arm)"}
