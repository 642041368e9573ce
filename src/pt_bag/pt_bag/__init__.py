"""Bag tools of pt_control: record (``pt-record``), replay, plot and export rosbag2 bags."""
