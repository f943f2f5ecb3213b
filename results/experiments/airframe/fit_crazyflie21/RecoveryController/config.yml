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
  threshold: 0.0108
  threshold_recovering: 0.0216
selection:
- knob: thresholds
  value:
  - 0.0216
  - 0.0432
  success: 0.4266666666666667
  terminated: 0.5566666666666666
  altitude_loss_median_m: 6.684356756337838
- knob: thresholds
  value:
  - 0.0108
  - 0.0216
  success: 0.4266666666666667
  terminated: 0.5566666666666666
  altitude_loss_median_m: 6.68433313943828
- knob: thresholds
  value:
  - 0.0432
  - 0.0864
  success: 0.42
  terminated: 0.5633333333333334
  altitude_loss_median_m: 6.684552326766031
- knob: 1.spin_up_rate
  value: 15.0
  success: 0.28
  terminated: 0.67
  altitude_loss_median_m: 10.0011694829118
- knob: 1.spin_up_rate
  value: 10.0
  success: 0.58
  terminated: 0.35
  altitude_loss_median_m: 4.917161915426909
- knob: 1.spin_up_rate
  value: 49.689
  success: 0.0
  terminated: 1.0
  altitude_loss_median_m: 5.893743352648392
- knob: 1.spin_up_rate
  value: 32.464
  success: 0.0
  terminated: 1.0
  altitude_loss_median_m: 8.264440141170326
- knob: 1.spin_up_rate
  value: 58.435
  success: 0.0
  terminated: 1.0
  altitude_loss_median_m: 5.181751326349032
- knob: 2.q_axis
  value:
  - 20.0
  - 20.0
  success: 0.0
  terminated: 1.0
  altitude_loss_median_m: 10.004133269913208
- knob: 2.q_axis
  value:
  - 5.0
  - 5.0
  success: 0.0
  terminated: 1.0
  altitude_loss_median_m: 10.002718086959591
- knob: 2.q_axis
  value:
  - 100.0
  - 100.0
  success: 0.0
  terminated: 1.0
  altitude_loss_median_m: 10.004599573024441
- knob: 2.q_axis
  value:
  - 1000.0
  - 2.0
  success: 0.0
  terminated: 1.0
  altitude_loss_median_m: 10.0060849986112
- knob: 2.omega_n
  value: 1.0
  success: 0.0
  terminated: 1.0
  altitude_loss_median_m: 10.004133269913208
- knob: 2.omega_n
  value: 0.7
  success: 0.0
  terminated: 1.0
  altitude_loss_median_m: 10.00498454914488
- knob: 2.omega_n
  value: 1.5
  success: 0.0
  terminated: 1.0
  altitude_loss_median_m: 10.00381385491432
