# Parameters of the floating_body node (ros2 run floating_body_node floating_body_node
# --ros-args --params-file config/params.yaml) and of the replay.  SI units.
floating_body:
  ros__parameters:
    database: ""                 # .npz database; empty: the bundled crane barge (package share)
    heading_deg: 90.0            # wave heading, Capytaine convention (90: toward +y, beam seas)
    time_step: 0.05              # simulator step [s]; the input is resampled to it
    horizon: 20.0                # prediction horizon [s]
    prediction_rate: 2.0         # predictions published per second [Hz]
    prediction_process: true     # predictions in a process of their own, at low CPU priority (false: a thread)
    prediction_stride: 4         # simulator steps between published prediction points (0.2 s)
    scene_rate: 5.0              # 3D scenes on the topic scene per second of input time [Hz]; 0: none (each
                                 # built only when it has a taker: a viewer, the bag)
    # linear damping added per mode, in the database's mode order
    # (surge, sway, heave, roll, pitch, yaw, pendulum_alpha, pendulum_gamma) [N s/m, N m s/rad]:
    # surge, sway and yaw 0.15 of critical with the station keeping below (the DP controller's damping,
    # 2 * 0.15 * (M + A) * 2 pi / 120 s; frequency_domain.dp_station_keeping; more would damp the
    # wave-frequency motions too, which a DP system's wave filter leaves alone: docs/method.md),
    # roll about 2 % of critical (bilge and skin friction that potential flow misses),
    # the pendulum about 1 % of critical (wire and air)
    extra_damping: [3.26e+5, 4.33e+5, 0.0, 1.0e+8, 0.0, 3.38e+8, 3.0e+6, 3.0e+6]
    # station keeping (DP) as a linear spring per mode, same order [N/m, N m/rad]; 0: free (drifts):
    # surge, sway and yaw natural periods of 120 s, a DP system's usual bandwidth, far below the waves
    # ((M + A) * (2 pi / 120 s)^2, A at the database's lowest frequency; frequency_domain.dp_station_keeping)
    station_keeping_stiffness: [5.69e+4, 7.56e+4, 0.0, 0.0, 0.0, 5.90e+7, 0.0, 0.0]
    payload_mass: 400000.0       # [kg]
    wire_length: 25.0            # [m]
    crane_tip: [30.0, 12.0, 45.0]  # body frame [m]
    wave_forecast_method: direct # one least-squares predictor per time ahead (or: ar)
    ar_order: 300                # wave forecast: coarse samples read back (300 s)
    ar_step: 1.0                 # their time step [s]
    ar_window: 1800.0            # its fit window [s]
    ar_refit_interval: 60.0      # [s]
    lift_max_wire_angle_deg: 1.0      # lift window: wire angle from the vertical, each axis [deg]
    lift_max_dynamic_tension: 200000.0  # |tension - m g| [N]
    lift_min_duration: 5.0       # [s]
    lift_confidence: 0.9
    input_gap_bridge: 2.0        # holes in the input up to this long are bridged [s]; longer: re-initialise
    max_elevation: 20.0          # |elevation| beyond this is refused [m]
    stamp_tolerance: 10.0        # input stamps farther than this from the node clock are refused [s]
                                 # (0: not checked; play bags with --clock and use_sim_time:=true)
    reacquire_samples: 5         # consistent samples behind the stream re-acquire it (a sensor clock reset)
    elevation_frame: ""          # frame id the samples must carry ("" accepts any)
    wave_reference_sensor: ""    # the sensor (frame id) that drives the vessel ("" = nearest the origin)
    wave_sensor_order: 120       # wave forecast with other sensors: coarse samples read back from each (reference too)
    wave_sensor_delay: 1.0       # other sensors are read this far behind the reference's latest sample [s]
    wave_sensor_position_tolerance: 2.0  # a sensor that moves farther [m] starts anew there
    earth_frame: world           # frames of the outputs
    body_frame: vessel
    crane_tip_frame: crane_tip
    record: true                 # record inputs and outputs to an MCAP bag (rosbag2 layout)
    record_process: true         # write the bag in a process of its own (false: a thread of the node)
    record_path: ""              # "" = floating_body_<UTC date-time> in the working directory
    record_compression: zstd
    record_max_file_size: 0      # roll over to a new .mcap after this many bytes (0: never)
    record_max_duration: 0.0     # ... or after this many seconds (0: never)
    record_prediction_period: 60.0  # keep one prediction per this many seconds in the bag (0: all)
    record_output_period: 0.5    # ... and the per-sample outputs once per this many seconds (0: all;
                                 # the input is kept whole: a replay of the bag gives them back)
    record_scene_period: 2.0     # ... and one 3D scene per this many seconds (0: all)
    record_flush_interval: 1.0   # the bag reaches the disk at least this often [s]
    diagnostics_period: 1.0      # /diagnostics period [s]
    executor: events             # events: rclpy's C++ EventsExecutor; single_threaded: the Python one
