algo: recovery
controller: RecoveryController
env_kwargs:
  vehicle: ../airframe.yml
options:
  case_options:
    '1':
      spin_up_rate: 15.0
    '2':
      q_axis:
      - 20.0
      - 20.0
      omega_n: 1.5
  threshold: 0.2
  threshold_recovering: 0.4
selection:
- knob: thresholds
  value:
  - 0.4
  - 0.8
  success: 1.0
  terminated: -0.0
  altitude_loss_median_m: 0.26801410635775963
- knob: thresholds
  value:
  - 0.2
  - 0.4
  success: 1.0
  terminated: -0.0
  altitude_loss_median_m: 0.25968362957784485
- knob: thresholds
  value:
  - 0.8
  - 1.6
  success: 1.0
  terminated: -0.0
  altitude_loss_median_m: 0.2858974365262634
- knob: 1.spin_up_rate
  value: 15.0
  success: 1.0
  terminated: -0.0
  altitude_loss_median_m: 0.7046227484930734
- knob: 1.spin_up_rate
  value: 10.0
  success: 0.98
  terminated: 0.02
  altitude_loss_median_m: 0.8390309397702786
- knob: 1.spin_up_rate
  value: 14.968
  success: 1.0
  terminated: -0.0
  altitude_loss_median_m: 0.7046227484930734
- knob: 1.spin_up_rate
  value: 9.779
  success: 0.98
  terminated: 0.02
  altitude_loss_median_m: 0.839308800317947
- knob: 1.spin_up_rate
  value: 17.603
  success: 1.0
  terminated: -0.0
  altitude_loss_median_m: 0.9472363761088527
- knob: 2.q_axis
  value:
  - 20.0
  - 20.0
  success: 1.0
  terminated: -0.0
  altitude_loss_median_m: 0.055516395213993874
- knob: 2.q_axis
  value:
  - 5.0
  - 5.0
  success: 1.0
  terminated: -0.0
  altitude_loss_median_m: 0.055516395213993874
- knob: 2.q_axis
  value:
  - 100.0
  - 100.0
  success: 1.0
  terminated: -0.0
  altitude_loss_median_m: 0.055516395213993874
- knob: 2.q_axis
  value:
  - 1000.0
  - 2.0
  success: 0.97
  terminated: -0.0
  altitude_loss_median_m: 0.05974061469685932
- knob: 2.omega_n
  value: 1.0
  success: 1.0
  terminated: -0.0
  altitude_loss_median_m: 0.055516395213993874
- knob: 2.omega_n
  value: 0.7
  success: 1.0
  terminated: -0.0
  altitude_loss_median_m: 0.07219421226640854
- knob: 2.omega_n
  value: 1.5
  success: 1.0
  terminated: -0.0
  altitude_loss_median_m: 0.04258775435785811
