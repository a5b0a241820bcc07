"""Thin rclpy adapters around the runtime step() classes."""
