"""
ROS-free numerical core: case, modes, generalized matrices, database, frequency domain.

Nothing under ``core`` imports rclpy or Capytaine.
"""

__all__: list[str] = []     # the core is used module by module (``from floating_body_node.core.model import ...``)
