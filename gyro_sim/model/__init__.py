"""
The rotor model of gyro_sim (MODEL.md): pure numpy/scipy (numba optional), no ROS.

- :mod:`params`: SI configuration, validation, dimensionless groups and scaling.
- :mod:`full`, :mod:`cubic`: the exact and the weakly nonlinear equations of motion.
- :mod:`slow`: the multiple-scales slow flow of the cubic model.
- :mod:`integrate`: time integration of full and cubic; :mod:`inputs`: substrate motion.
- :mod:`electronics`: demodulation, calibration and rate estimates.
"""
