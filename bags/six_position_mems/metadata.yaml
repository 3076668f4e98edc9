rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data: null
  duration:
    nanoseconds: 79000030242
  files:
  - duration:
      nanoseconds: 79000030242
    message_count: 16583
    path: six_position_mems.mcap
    starting_time:
      nanoseconds_since_epoch: 1764999999999994428
  message_count: 16583
  relative_file_paths:
  - six_position_mems.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1764999999999994428
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 7896
    topic_metadata:
      name: /imu/data_raw
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/Imu
      type_description_hash: 
        RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
  - message_count: 791
    topic_metadata:
      name: /imu/temperature
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/Temperature
      type_description_hash: 
        RIHS01_72514a14126ab9f8a9abec974c78e5610a367b59db5da355ff1fb982d5bad4b8
  - message_count: 7896
    topic_metadata:
      name: /ground_truth/odometry
      offered_qos_profiles: []
      serialization_format: cdr
      type: nav_msgs/msg/Odometry
      type_description_hash: 
        RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0
  version: 9
