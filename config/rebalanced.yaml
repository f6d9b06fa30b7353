# The fabricated part of config/fabricated.yaml (the same rotor, imperfections, noise,
# readout and temperature, below unchanged) read by force rebalance (../shared/MODEL.md
# section 11, docs/loops.md "Force rebalance"): per sensed axis an in-phase command v_c
# (h -> h - v_c) and a quadrature command v_s (k -> k - v_s) hold the demodulated tilt
# amplitudes at zero, by a PI updated once per drive period at a 100 Hz closed-loop
# bandwidth. The rate is read from the in-phase command through the closed-loop factory
# calibration. Quadrature nulling is off: force rebalance's quadrature command does its job,
# and enabling both is an error. The drive loop holds the drive (20 Hz amplitude control,
# 100 Hz phase lock; noises 0 and locked at power-on, as config/closed_loop.yaml's).
#
# A fabricated part: the rotor of config/default.yaml (same device and drive) with the
# imperfections a real wafer gives it (../shared/MODEL.md section 8), at magnitudes of the
# order that the MEMS-gyroscope literature reports for as-fabricated vibratory gyros before
# electronic quadrature compensation. They are orders of magnitude for a plausible part, not
# the data of one product:
# - mode split and its angle: as-fabricated frequency splits of 0.1 to 1 % are typical
#   (Acar & Shkel, "MEMS Vibratory Gyroscopes", Springer 2009, ch. 2-3); dk = 2e-3 splits
#   the tilt frequencies by about 0.1 %, twice the resonance half-width 1 / (2 Q);
# - quadrature far above full scale (hundreds of deg/s) is the rule without compensation
#   (Tatar, Alper & Akin, J. MEMS 21(3), 2012; Saukoski, thesis, Helsinki University of
#   Technology, 2008): k = 2e-4 gives about 1 rad/s (70 deg/s) here (MODEL.md: k = 1e-3
#   gives about 6 rad/s);
# - damping asymmetry of a few percent (squeeze-film gaps vary across the die);
# - a mass-centre offset of tens of nm (lithography overlay and etch asymmetry of a 150 um
#   rotor), a pickoff misalignment of 2 mrad (0.1 deg) and a demodulation phase error of
#   5 mrad (a 40 ns delay at the 20.5 kHz drive).
# `gyro-sim calibrate --config fabricated` prints what they do, beside the closed forms.
device:
  mass: 3.294e-10          # kg: 2330 * pi * (150e-6)^2 * 2e-6
  radius: 1.5e-4           # m, rim radius where the springs attach
  inertia_inplane: null    # kg m^2, thin disk m R^2 / 4
  inertia_axial: null      # kg m^2, thin disk m R^2 / 2
  torsion_stiffness: 8.0e-9   # N m / rad, tethers' torsion
  torsion_cubic: 0.0       # N m / rad^3
  spring_stiffness: 1.6    # N / m
  spring_length: 4.0e-5    # m, l0 (pre-stretched length)
  prestretch: 0.25         # Delta = (l0 - lu) / l0
  q_tilt: 1000
  q_bounce: 1000
  gap: 5.0e-6              # m, rotor-substrate gap
drive:
  amplitude: 0.05          # rad, Phi
  frequency_hz: null       # tuned: wd = w_t
  tracking: resonance      # the drive loop follows the resonance as the temperature moves it

imperfections:
  inertia_asymmetry: 1.0e-3          # dI: thickness and radius variations
  tilt_stiffness_mismatch: 2.0e-3    # dk: about a 0.1 % split of the tilt frequencies
  tilt_stiffness_angle: 0.3          # rad, principal axis of the stiffness split
  tilt_damping_mismatch: 0.02        # dc: 2 %
  tilt_damping_angle: -0.5           # rad
  drive_sense_stiffness: [2.0e-4, -1.0e-4]   # (k1, k2): the quadrature
  drive_sense_damping: [5.0e-5, 2.0e-5]      # (h1, h2): the zero-rate bias
  mass_offset: [4.0e-8, -3.0e-8, 2.0e-8]     # m, in the rotor frame: g-sensitivity
  pickoff_angle: 2.0e-3              # rad
  demodulation_phase_error: 5.0e-3   # rad
calibration:
  trim_bias: true                    # the factory trims the zero-rate output at 1 g, 25 C
  cross_axis_compensation: false     # per-axis gains, as most parts ship
# Noise, readout and temperature (../shared/MODEL.md section 9), of the order of a consumer
# MEMS gyroscope: docs/noise.md shows what each term does and the densities it gives. No
# product's figures: the terms are IEEE Std 952's (the datasheet's Allan fit measures them),
# the densities one-sided (sqrt(2) N for white noise, as a spectrum analyser reads them).
noise:
  thermomechanical: true     # Brownian torques: about 1.2e-4 rad/s/sqrt(Hz) here, the floor
  pickoff: 4.0e-9            # rad/sqrt(Hz) on each measured tilt (0.6 pm/sqrt(Hz) at the rim):
                             # about 1e-4 rad/s/sqrt(Hz) of rate through the 5.5e-5 rad/(rad/s) gain
  rate_white: 0.0            # rad/sqrt(s): the white noise is the physics' and the pickoff's
  bias_instability: 5.0e-5   # rad/s (10 deg/h), a consumer part's
  bias_instability_band: [1.0e-3, 1.0]
  rate_random_walk: 2.0e-6   # rad/s/sqrt(s)
  turn_on_bias: 1.0e-3       # rad/s (0.06 deg/s) 1 sigma: turn-on to turn-on repeatability
  seed: 0
readout:
  bandwidth_hz: 100.0        # the rotor rings at its drive-to-tilt detuning (about 200 Hz)
  filter_order: 2
  resolution: 8.7e-5         # rad/s per LSB (0.005 deg/s)
temperature:
  reference_c: 25.0          # the factory calibration and trim
  initial_c: 25.0
  stiffness_tc: -6.0e-5      # 1/K: Young's modulus of polysilicon
  q_tc: -1.0e-3              # 1/K: gas damping grows with the viscosity
electronics:
  drive_loop: {enabled: true, amplitude_bandwidth_hz: 20.0, phase_bandwidth_hz: 100.0}
  quadrature_nulling: {enabled: false}      # refused together with force rebalance
  # feedback_tc (1/K): the electrodes' own drift of torque per command (0: the scale factor
  # moves only with the drive frequency, docs/loops.md)
  sense: {mode: force_rebalance, bandwidth_hz: 100.0, feedback_tc: 0.0}
