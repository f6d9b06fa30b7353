# Paper section VI: no input rotation; initial tilts and an initial bounce offset.
duration: 0.06
sample_rate: 3715
inputs:
  angular_velocity: [{t: 0.0, value: [0.0, 0.0, 0.0]}]
initial: {alpha: 0.002, beta: 0.002, z: 1.0e-7}
