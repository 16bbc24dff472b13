# recorder node: rosbag2-compatible MCAP recording (liftsim_ros.nodes.recorder).
#   recorder --ros-args --params-file config/recorder.yaml -p output:=bags/run1
# Empty lists cannot be typed by ROS: leave `topics` / `exclude` out to record all topics.
recorder:
  ros__parameters:
    output: ""                    # bag directory; "" = bags/rec-<YYYYmmdd-HHMMSS>; must not exist
    # topics: ["/car/accel"]      # only these topics (absent or empty: every topic)
    # exclude: ["/rosout"]        # regular expressions (full match) never recorded
    include_hidden: false         # also record hidden topics (/_...) when recording all
    max_bag_size_bytes: 0         # split into a new .mcap at this size (0: never, else >= 1024)
    max_bag_duration_s: 0.0       # split after this much log time (0.0: never)
    queue_size: 100000            # messages buffered for the writer thread; more are dropped and counted
    subscription_depth: 1000      # keep_last depth of each raw subscription
    chunk_size_bytes: 786432      # uncompressed MCAP chunk size; the unit of compression
    compression: zstd             # zstd | lz4 | none
    flush_period_s: 1.0           # close the open chunk and hand it to the OS this often: a SIGKILLed
                                  # recorder loses at most this much (0.0: only full chunks)
    discovery_period_s: 1.0       # poll the graph for new topics this often
    diagnostics_period_s: 1.0     # drop counts and write lag on /diagnostics this often
    tf: true                      # also write /tf_static and /tf computed from /drive/state and
                                  # /building/sway/state (tf2_msgs is not on DDS here; see README, Frames)
    case: ""                      # lift YAML the frames' heights come from ("" = embedded thesis high-rise)
