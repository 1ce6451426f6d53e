rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  duration:
    nanoseconds: 1199900000000
  starting_time:
    nanoseconds_since_epoch: 1767225600000000000
  message_count: 18000
  topics_with_message_count:
  - topic_metadata:
      name: /wave_elevation
      type: geometry_msgs/msg/PointStamped
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_4c0296af86e01e562e9e0405d138a01537247580076c58ea38d7923ac1045897
    message_count: 18000
  compression_format: ''
  compression_mode: ''
  relative_file_paths:
  - jonswap_beam_buoy_0.mcap
  files:
  - path: jonswap_beam_buoy_0.mcap
    starting_time:
      nanoseconds_since_epoch: 1767225600000000000
    duration:
      nanoseconds: 1199900000000
    message_count: 18000
  custom_data:
    created_by: floating-body waves
    wave_heading_deg: '90.0'
    frame_id: radar buoy
    start_time_ns: '1767225600000000000'
    samples: '18000'
    wave_kind: jonswap
    hs_m: '2.0'
    tp_s: '9.0'
    gamma: '3.3'
    seed: '1'
    n_components: '600'
    omega_min_rad_s: '0.20196198289468434'
    omega_max_rad_s: '2.4976396038640845'
    probes: radar:0:0:10 buoy:0:-150:5
    water_depth_m: inf
    rate_hz: '10.0'
    duration_s: '1200.0'
    start_time: '2026-01-01T00:00:00Z'
  ros_distro: jazzy
