"""ROS 2 interoperability commands (``replay``, ``link``)."""
