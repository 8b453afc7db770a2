# Recorder node (aliquot_planner.nodes.recorder): every topic under `namespace` plus extra_topics into a
# rosbag2 (v9, MCAP) bag written with rosbags. Start: recorder --ros-args --params-file config/recorder.yaml
/**:
  ros__parameters:
    bag_path: ""                  # bag directory; "" = build/bags/<UTC YYYYmmdd-HHMMSS>
    namespace: "/aliquot"         # every topic under it is recorded (discovered periodically)
    extra_topics: ["/diagnostics"]
    discovery_period_s: 0.5       # how often the graph is scanned for new topics [s]
    flush_period_s: 0.5           # chunk + metadata flush period [s], in (0, 1]: a SIGKILL loses at most this
    fsync: true                   # fsync after each flush (survives a machine crash too, not only a kill)
    diagnostics_period_s: 1.0     # period of the recorder's own /diagnostics status [s]
    max_bag_size_bytes: 1073741824  # a day's work in pieces: a new bag when the MCAP reaches 1 GiB [B] (0 = never)
    max_bag_duration_s: 3600.0      # ... or after an hour of recording [s] (0 = never); pieces <bag>_1, <bag>_2, ...
