"""Thin rclpy nodes over the core: replay, calibration, integrator, summary, and the pipeline.

Each module defines one ``Node`` subclass and a ``main()`` console entry point built on
:func:`subsea_imu_ros.nodes._main.run`.
"""
