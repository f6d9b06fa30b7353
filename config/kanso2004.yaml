# The setup of the paper's section VI (Kanso, Szeri & Pisano, J. MEMS 2004), as gyro_sim
# reads it: quality factor 1000 for tilt and bounce, drive tuned to the linear tilt resonance
# (wd = w_t), a drive amplitude of a few hundredths of a radian, and inputs measured by
# eps = rate / w_t = 0.01 (the scenarios in test/scenarios use rates of 0.01 w_t, about
# 930 rad/s here). The paper's own numbers are not reproduced in MODEL.md; this device is a
# consistent one of the same kind: the rotor of config/default.yaml on shorter, less
# pre-stretched springs, so that the drive's stiffening (a large coefficient times eps) sets
# a strong detuning and tilts of order eps stay below the gap at eps = 0.01.
device:
  mass: 3.294e-10          # kg
  radius: 1.5e-4           # m
  inertia_inplane: null    # thin disk
  inertia_axial: null      # thin disk
  torsion_stiffness: 8.0e-9   # N m / rad
  torsion_cubic: -2.1e-6   # N m / rad^3: softening tethers offset most of the springs' hardening
  spring_stiffness: 1.6    # N / m
  spring_length: 2.0e-5    # m
  prestretch: 0.1
  q_tilt: 1000
  q_bounce: 1000
  gap: 4.0e-6              # m
drive:
  amplitude: 0.05          # rad
  frequency_hz: null       # tuned
