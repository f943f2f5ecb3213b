algo: recovery
controller: RecoveryController
env_kwargs:
  vehicle: ../airframe.yml
options:
  case_options:
    '1':
      spin_up_rate: 10.0
    '2':
      q_axis:
      - 20.0
      - 20.0
      omega_n: 1.0
  threshold: 0.2
  threshold_recovering: 0.4
selection:
- knob: thresholds
  value:
  - 0.4
  - 0.8
  success: 1.0
  terminated: -0.0
  altitude_loss_median_m: 0.0343857310926318
- knob: thresholds
  value:
  - 0.2
  - 0.4
  success: 1.0
  terminated: -0.0
  altitude_loss_median_m: 0.033873032399063696
- knob: thresholds
  value:
  - 0.8
  - 1.6
  success: 1.0
  terminated: -0.0
  altitude_loss_median_m: 0.0360340416340638
- knob: 1.spin_up_rate
  value: 15.0
  success: 1.0
  terminated: -0.0
  altitude_loss_median_m: 0.0453381652616871
- knob: 1.spin_up_rate
  value: 10.0
  success: 1.0
  terminated: -0.0
  altitude_loss_median_m: 0.03758303754688885
- knob: 1.spin_up_rate
  value: 20.102
  success: 1.0
  terminated: -0.0
  altitude_loss_median_m: 0.14724254498041756
- knob: 1.spin_up_rate
  value: 13.134
  success: 1.0
  terminated: -0.0
  altitude_loss_median_m: 0.05017993739916271
- knob: 1.spin_up_rate
  value: 23.64
  success: 1.0
  terminated: -0.0
  altitude_loss_median_m: 0.22844312567337166
- knob: 2.q_axis
  value:
  - 20.0
  - 20.0
  success: 1.0
  terminated: -0.0
  altitude_loss_median_m: 0.03871931829043174
- knob: 2.q_axis
  value:
  - 5.0
  - 5.0
  success: 0.97
  terminated: -0.0
  altitude_loss_median_m: 0.03871931829043174
- knob: 2.q_axis
  value:
  - 100.0
  - 100.0
  success: 1.0
  terminated: -0.0
  altitude_loss_median_m: 0.03871931829043174
- knob: 2.q_axis
  value:
  - 1000.0
  - 2.0
  success: 0.86
  terminated: -0.0
  altitude_loss_median_m: 0.06264066523312728
- knob: 2.omega_n
  value: 1.0
  success: 1.0
  terminated: -0.0
  altitude_loss_median_m: 0.03871931829043174
- knob: 2.omega_n
  value: 0.7
  success: 1.0
  terminated: -0.0
  altitude_loss_median_m: 0.045236777040728704
- knob: 2.omega_n
  value: 1.5
  success: 0.98
  terminated: -0.0
  altitude_loss_median_m: 0.035641309724557146
