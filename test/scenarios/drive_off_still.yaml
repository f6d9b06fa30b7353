# Reference for drive_off_vibration.yaml: the same without the vibration.
duration: 0.03
sample_rate: 3715
drive: {amplitude: 0.0}
inputs:
  angular_velocity: [{t: 0.0, value: [0.0, 0.0, 0.0]}]
initial: {alpha: 0.002, beta: 0.002}
