"""rosbag2-compatible MCAP recording, replay, and the offline analysis of the lab."""
