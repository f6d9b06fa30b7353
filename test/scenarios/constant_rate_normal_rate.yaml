# Paper section VI: constant rate about E1 plus an equal normal rate about E3.
duration: 0.06
sample_rate: 3715
inputs:
  angular_velocity: [{t: 0.0, value: [93.389, 0.0, 93.389]}]
