"""ROS-free numerical core: case, modes, generalized matrices, database, frequency domain.

Nothing under ``core`` imports rclpy or Capytaine.
"""
