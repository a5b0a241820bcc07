"""Message <-> numpy conversion, Float64MultiArray layouts, QoS profiles, MCAP bags."""
