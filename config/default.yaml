# Default device: a polysilicon rotor (density 2330 kg/m^3) of 150 um radius and 2 um
# thickness, suspended by four short, strongly pre-stretched springs. Tilt resonance about
# 20.5 kHz, bounce about 11 kHz, Q = 1000, drive tuned to the linear tilt resonance; the mean
# stiffening by the drive then detunes the tilt by about one percent (c_phi Phi^2 / 4), far
# more than the resonance's half-width 1 / (2Q): that sets the gain (5.5e-5 rad per rad/s)
# and keeps the rim below the 5 um gap up to about 1000 rad/s.
# `gyro-sim calibrate --config config/default.yaml` prints the derived numbers.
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
