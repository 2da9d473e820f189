"""The twin's ROS 2 side over Cyclone DDS: franka_ros2's topics and franka_gripper's actions,
written from the message definitions and sharing no code with the Rust stack."""
