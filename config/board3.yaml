# A 3-axis rate board: two ADXRS290-like dual-axis parts (config/adxrs290.yaml), one flat,
# one stood on its edge, so that the pair senses x, y and z (docs/assembly.md).
# - xy lies flat: its E1, E2 are the board's x, y.
# - z is pitched by -90 degrees: its E1 points along the board's +z (E2 stays along +y,
#   read by xy already; its E3 points along -x).
# Each part has its own noise seed; the board's misalignment is the small rotation of the
# frame the parts sit in from the board frame (0 here: a nominal board).
assembly:
  parts:
    - name: xy
      config: adxrs290
      seed: 2901
      mounting_rpy: [0.0, 0.0, 0.0]        # rad: roll, pitch, yaw of E in the board frame
      position: [0.0, 0.0, 0.0]            # m: its place on the board
    - name: z
      config: adxrs290
      seed: 2902
      mounting_rpy: [0.0, -1.5707963267948966, 0.0]
      position: [0.01, 0.0, 0.0]
  misalignment_rpy: [0.0, 0.0, 0.0]        # rad, at most 0.05 (a small rotation)
  axes: {x: xy.rate_1, y: xy.rate_2, z: z.rate_1}
