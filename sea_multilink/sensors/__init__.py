"""The sensors' own models, below the simulator, the estimators and calibration, which all use
them: the accelerometer model h(q, q̇, q̈, mount, bias) with its Jacobians
(:mod:`.accel_model`, compiled in :mod:`.kernels`) and the sensor's low-pass filter
(:mod:`.lowpass`)."""
