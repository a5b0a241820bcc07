"""Multi-process fault-injection suite: the colcon-installed node executables on real DDS."""
