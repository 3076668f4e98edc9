"""subsea_imu_ros: low-cost IMU processing for sub-sea launches on ROS 2 Jazzy.

Layers (imports only go downward):

* ``subsea_imu_ros.core``  -- numpy/scipy only, never ROS: types, quaternions, calibration,
  Allan analysis, segmentation, Algorithm I (geometric), Algorithm II (strapdown), simulator.
* adapters -- ``bagio`` (rosbags <-> core types), ``conversions`` (sensor_msgs <-> core types),
  ``params`` (ROS parameters -> frozen configs).
* entry points -- ``nodes/`` (thin rclpy nodes) and ``cli`` (the ``subsea-imu`` command).

Frames and units are fixed once in ``msg_conventions/`` and :mod:`subsea_imu_ros.core.frames`.
"""

__version__ = "0.1.0"
