"""Post-processing for engineers: RAO tables and figures (ROS-free; matplotlib only where it plots)."""
