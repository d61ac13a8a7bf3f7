"""Real hardware behind the driver interfaces: UR arms (ur_rtde), Robotiq grippers (URCap socket),
ABB YuMi (RWS + EGM), RealSense and Azure Kinect cameras, and a replay camera.

Vendor libraries are optional extras (``pickcell[ur]``, ``pickcell[realsense]``, ...) imported
when a driver connects; choosing a driver whose extra is missing is a config error that says what
to install (:mod:`drivers.vendor`). See docs/drivers.md for the contract and safety rules.
"""
