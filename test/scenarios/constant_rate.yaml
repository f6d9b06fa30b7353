# Paper section VI: constant rate about E1 (0.1 eps w_t with eps = 0.01), nothing else.
duration: 0.06
sample_rate: 3715
inputs:
  angular_velocity: [{t: 0.0, value: [93.389, 0.0, 0.0]}]
