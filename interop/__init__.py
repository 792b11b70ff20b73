"""ROS 2 without ROS: trials as rosbag2 bags (:mod:`interop.bag`), replay of robot logs
(:mod:`interop.replay`), a live Foxglove view (:mod:`interop.live`) and a link to real robots:
:class:`interop.link.Link` (observations in, safe commands and decisions out) and the rosbridge
client built on it (:mod:`interop.rosbridge`).

Imports go ``cli → interop → sim → sa_rules``; the optional packages (rosbags, roslibpy,
foxglove-sdk) are imported inside the functions that need them, so that a missing extra is one
line naming it.
"""
