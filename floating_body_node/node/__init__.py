"""The ROS layer: parameters, message conversions, the pipeline shared with the replay, recorder, node."""
