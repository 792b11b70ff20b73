"""ROS 2 without ROS: trials as rosbag2 bags, replay of robot logs, a live Foxglove view and a
rosbridge link to real robots.

Imports go ``cli → interop → sim → sa_rules``; the optional packages (rosbags, roslibpy,
foxglove-sdk) are imported inside the functions that need them, so that a missing extra is one
line naming it.
"""
