# Parameters of gyro_node (a ROS 2 params file):
#   gyro_node --ros-args --params-file config/node_example.yaml
# Floating-point parameters need a decimal point (10.0, not 10): rclpy keeps declared types.
gyro_node:
  ros__parameters:
    config_file: default        # a YAML path or a shipped name (default, kanso2004)
    model: slow                 # slow (real time), cubic, full
    frame_id: gyro_link         # frame of the outputs: the sensor frame E
    mounting_rpy: [0.0, 0.0, 0.0]   # rad, E in the input frame: R = Rz(yaw) Ry(pitch) Rx(roll)
    lever_arm: [0.0, 0.0, 0.0]  # m, the gyro's position in the input frame
    output_rate: 0.0            # Hz by input stamp; 0 = one output per input
    twist_linear: gravity       # gravity or differentiate (for substrate/twist*)
    up_axis: '+z'               # the twist input frame's up axis
    max_gap: 0.01               # s, longer input gaps are reported
    reset_on_gap: false         # true: a gap beyond max_gap restarts the emulation
    rate_range: 1000.0          # rad/s full scale; 0 = unlimited
    rate_stddev: 0.0            # rad/s; 0 = the model error budget (1 % of the rate read)
    record: ''                  # MCAP file to record inputs and outputs to; '' = off
    # temperature_c (deg C) and noise_seed default to the configuration's temperature.initial_c
    # and noise.seed; set them here to override (both read-only once the node runs)
