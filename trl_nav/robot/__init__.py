"""Robot-side runtime: turn real sensor messages into the policy's inputs (no ROS needed)."""
