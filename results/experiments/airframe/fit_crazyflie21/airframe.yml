# Bitcraze Crazyflie 2.x: mass, inertia, arm and the torque-to-thrust ratio of Förster's
# identification (ETH Zurich, 2015), the thrust coefficient, rotor limits and motor time constant
# of rotorpy's crazyflie_params.py (which cites Förster). An "x" layout (rotors at 45 deg).
# (rotorpy's own inertia, 1.43e-5 / 1.43e-5 / 2.89e-5, breaks the triangle inequality: refused.)
format: 1
name: Crazyflie 2.x (Förster 2015, rotorpy)
source: "J. Förster, System Identification of the Crazyflie 2.0 Nano Quadrocopter, bachelor thesis, ETH Zurich, 2015; rotorpy (S. Folk et al., 2023), rotorpy/vehicles/crazyflie_params.py"
mass: {value: 0.027, unit: kg, source: "Förster 2015"}
inertia: {value: [16.571710e-6, 16.655602e-6, 29.261652e-6], unit: kg m^2, source: "Förster 2015, the diagonal of the identified inertia (the off-diagonal terms, under 1.8e-6, dropped)"}
rotors:
  unit: m
  source: "Förster 2015: 0.046 m from the centre to each motor, an x layout; spins as rotorpy's rotor_directions (1, -1, 1, -1)"
  positions: [[0.032527, 0.032527], [0.032527, -0.032527], [-0.032527, -0.032527], [-0.032527, 0.032527]]
  spin: [1, -1, 1, -1]
thrust_coefficient: {value: 2.3e-8, unit: N s^2/rad^2, source: "rotorpy crazyflie_params.py: k_eta (after Förster 2015)"}
kappa_tau: {value: 5.964552e-3, unit: m, source: "Förster 2015: torque-to-thrust ratio"}
thrust_max: {value: 0.1597, unit: N, source: "Förster 2015: the PWM-to-thrust fit 2.130295e-11 u^2 + 1.032633e-6 u + 5.484560e-4 at full command u = 65535"}
thrust_min: {value: 0.0, unit: N, source: "rotorpy crazyflie_params.py: rotor_speed_min 0"}
motor_time_constant: {value: 0.072, unit: s, source: "rotorpy crazyflie_params.py: tau_m"}
propeller_inertia: {value: [0.0, 0.0], unit: kg m^2, source: "not identified: taken as 0"}
yaw_drag: {value: 1.463e-5, unit: N m s/rad, source: "not identified; assumed: the paper's yaw damping time I_zz / gamma = 0.0055 / 0.00275 = 2 s, scaled to this I_zz (without yaw drag there is no steady yaw rate and so no periodic solution)"}
