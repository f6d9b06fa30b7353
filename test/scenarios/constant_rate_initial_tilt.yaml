# Paper section VI: constant rate about E1 and a small initial tilt of the other axis.
duration: 0.06
sample_rate: 3715
inputs:
  angular_velocity: [{t: 0.0, value: [93.389, 0.0, 0.0]}]
initial: {alpha: 0.002}
