"""The twin's ROS 2 side over Cyclone DDS: franka_ros2's topics and franka_gripper's actions,
written from the message definitions and sharing no code with the Rust stack.

    node = TwinNode(domain, loopback, ["left", "right"], objects, Rates(), camera=False)
    gripper = GripperActionServer(node.entities, ["left", "right"], backend, now_ns=sim_ns)
    loop: node.publish(snapshot); gripper.spin_once(); node.wait_commands(t) / take_commands()
"""

from .actions import GripperActionServer, GripperBackend, GripperProgress
from .node import ArmSnapshot, Commands, Rates, Snapshot, TwinNode, ground_truth

__all__ = ["ArmSnapshot", "Commands", "GripperActionServer", "GripperBackend",
           "GripperProgress", "Rates", "Snapshot", "TwinNode", "ground_truth"]
